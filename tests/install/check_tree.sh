#!/bin/sh
# What `cmake --install --prefix PREFIX` gave (issue 23): the binary finds its installed data from
# any folder, one man page per command (the commands read from the installed binary's --help),
# bash completions that complete commands, options, choices and machines, the udev rules and the
# CMake package. Usage: check_tree.sh PREFIX
set -eu
prefix=$(cd "$1" && pwd)
bin=$prefix/bin/ductus
fail() { echo "check_tree: $*" >&2; exit 1; }
for f in bin/ductus share/ductus/examples/loops.plan.json share/ductus/machines/axidraw.json \
         share/ductus/reference/svg/axidraw-woolf.svg share/man/man1/ductus.1 \
         share/bash-completion/completions/ductus share/zsh/vendor-completions/_ductus \
         lib/udev/rules.d/70-ductus.rules lib/cmake/ductus/ductusConfig.cmake \
         lib/cmake/ductus/ductusConfigVersion.cmake lib/cmake/ductus/ductusTargets.cmake \
         lib/libductus_planner.a include/ductus/planner/plan.hpp include/ductus/firmware_link/framing.h; do
  [ -e "$prefix/$f" ] || fail "missing $f"
done
[ -x "$bin" ] || fail "bin/ductus is not executable"

# --version from a folder outside the build and source trees: version, commit, the installed data.
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
version=$(cd "$scratch" && env -u DUCTUS_DATA_DIR timeout 30 "$bin" --version)
echo "$version"
echo "$version" | head -1 | grep -Eq '^ductus [0-9]+\.[0-9]+\.[0-9]+ \(' || fail "--version: $version"
echo "$version" | grep -qx "data: $prefix/share/ductus (installed)" || fail "--version does not name the installed data: $version"

# One man page per command and subcommand, as --help lists them (CLI11: "Subcommands:" then "  name  …").
commands() {  # $@: command path; prints its subcommands
  timeout 30 "$bin" "$@" --help | awk '/^Subcommands:/ { on = 1; next } on && /^  [a-z]/ { print $1 } on && /^$/ { on = 0 }'
}
pages=0
walk() {  # $@: the command path (the page is ductus-PATH-SUB.1)
  for sub in $(commands "$@"); do
    page=$(echo ductus "$@" "$sub" | tr ' ' '-').1
    [ -f "$prefix/share/man/man1/$page" ] || fail "no man page $page"
    pages=$((pages + 1))
    walk "$@" "$sub"
  done
}
walk
[ "$pages" -ge 20 ] || fail "only $pages subcommand man pages"
ls "$prefix/share/man/man1" | grep -q generate-docs && fail "the hidden generate-docs command has a man page"
grep -q '^\.SH OPTIONS' "$prefix/share/man/man1/ductus-compile.1" || fail "ductus-compile.1 has no OPTIONS"
grep -q 'machine' "$prefix/share/man/man1/ductus-compile.1" || fail "ductus-compile.1 does not document --machine"
# The pages are valid man(7) where groff is installed (not on a minimal Debian).
if command -v groff >/dev/null 2>&1; then
  for page in "$prefix"/share/man/man1/*.1; do
    warnings=$(groff -k -man -Tutf8 -ww -z "$page" 2>&1) || fail "groff failed on $page: $warnings"
    [ -z "$warnings" ] || fail "groff warns on $(basename "$page"): $warnings"
  done
fi
echo "man pages: $((pages + 1))"

# bash completion: COMPREPLY for a few command lines.
complete_line() {  # the words; the last is the one being completed
  timeout 30 bash -c '
    . "$0"
    COMP_WORDS=("$@"); COMP_CWORD=$(($# - 1))
    _ductus
    printf "%s\n" "${COMPREPLY[@]}" | sort | tr "\n" " "' "$prefix/share/bash-completion/completions/ductus" "$@"
}
expect() {  # expect "WORDS…" "substring of the sorted replies"
  got=$(complete_line $1 "${3-}")
  case " $got" in *" $2 "*) ;; *) fail "completing '$1 ${3-}': expected '$2' in '$got'" ;; esac
}
expect "ductus" "compile" com
expect "ductus" "ports" po
expect "ductus sim" "run serve" ""
expect "ductus sim serve" "arm ebb grbl" ""
expect "ductus compile" "--machine" --ma
expect "ductus compile --format" "ebb gcode setpoints" ""
expect "ductus compile --machine" "axidraw axidraw-a1" axi
expect "ductus plot --machine" "grbl-servo grbl-z" grbl
expect "ductus sim run --machine" "scara" sc
touch "$scratch/tag.gml" "$scratch/notes.odt"
got=$(cd "$scratch" && complete_line ductus compile "")
case "$got" in *tag.gml*) ;; *) fail "completing a drawing: got '$got'" ;; esac
case "$got" in *notes.odt*) fail "completing a drawing offered notes.odt: '$got'" ;; esac
if command -v zsh >/dev/null 2>&1; then
  zsh -n "$prefix/share/zsh/vendor-completions/_ductus" || fail "_ductus is not valid zsh"
fi

# The CMake package points into the prefix only, not at the source or build tree.
if grep -n "$(cd "$(dirname "$0")/../.." && pwd)" "$prefix"/lib/cmake/ductus/*.cmake; then
  fail "the CMake package refers to the source tree"
fi
grep -q 'ductus::planner' "$prefix/lib/cmake/ductus/ductusTargets.cmake" || fail "no ductus::planner target"
grep -q 'SUBSYSTEM!="tty"' "$prefix/lib/udev/rules.d/70-ductus.rules" || fail "udev rules"
echo "check_tree: ok"
