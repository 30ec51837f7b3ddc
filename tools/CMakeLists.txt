# The ductus CLI: every file under ductus/ is compiled in; subcommands register themselves
# (command.hpp). ductus/ holds what commands share, commands/ the subcommands, bench/ the
# benchmarks, studio/ the local web studio.
file(GLOB_RECURSE DUCTUS_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/ductus/*.cpp)
add_executable(ductus ${DUCTUS_CLI_SOURCES})
target_include_directories(ductus PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/ductus)
target_link_libraries(ductus PRIVATE ductus_options ductus::planner ductus::motion ductus::firmware_link
  ductus::drivers ductus::sim CLI11::CLI11 nlohmann_json::nlohmann_json pugixml::pugixml Threads::Threads)
# The data folder (tools/ductus/data_dir.cpp): PREFIX/share/ductus relative to PREFIX/bin when
# installed; the sources' data/ only for the binary in this build folder.
file(RELATIVE_PATH DUCTUS_INSTALL_DATA_RELATIVE ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_DATADIR}/ductus)
target_compile_definitions(ductus PRIVATE DUCTUS_VERSION="${PROJECT_VERSION}"
  DUCTUS_SOURCE_DATA_DIR="${DUCTUS_SOURCE_DATA_DIR}")
# Only data_dir.cpp needs these (and the generated header below): the other files keep their flags.
set_source_files_properties(ductus/data_dir.cpp PROPERTIES
  COMPILE_DEFINITIONS "DUCTUS_BUILD_BIN_DIR=\"${CMAKE_CURRENT_BINARY_DIR}\";DUCTUS_INSTALL_DATA_RELATIVE=\"${DUCTUS_INSTALL_DATA_RELATIVE}\""
  INCLUDE_DIRECTORIES ${CMAKE_CURRENT_BINARY_DIR}/generated)

# The commit for `ductus --version`, read at build time (cmake/DuctusGitInfo.cmake rewrites the
# header only when it changes). Packagers building outside git set DUCTUS_GIT_COMMIT.
find_package(Git QUIET)
set(DUCTUS_GIT_COMMIT "" CACHE STRING "Commit reported by --version when the sources are not a git checkout")
set(DUCTUS_GIT_DESCRIBE "" CACHE STRING "git describe reported by --version with DUCTUS_GIT_COMMIT")
set(DUCTUS_BUILD_INFO ${CMAKE_CURRENT_BINARY_DIR}/generated/ductus_build_info.hpp)
add_custom_target(ductus_build_info
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${DUCTUS_BUILD_INFO} -DGIT=${GIT_EXECUTABLE}
    -DCOMMIT=${DUCTUS_GIT_COMMIT} -DDESCRIBE=${DUCTUS_GIT_DESCRIBE} -P ${PROJECT_SOURCE_DIR}/cmake/DuctusGitInfo.cmake
  BYPRODUCTS ${DUCTUS_BUILD_INFO} COMMENT "Reading the git commit for --version" VERBATIM)
add_dependencies(ductus ductus_build_info)

# --- ductus studio (issue 10): cpp-httplib and the page compiled into the binary ------------------
# Debian's libcpp-httplib-dev: httplib.h declares, libcpp-httplib.so implements (built with TLS, zlib
# and brotli, so its pkg-config defines must match on the one file that includes the header).
find_path(HTTPLIB_INCLUDE_DIR httplib.h PATHS /usr/include REQUIRED)
target_include_directories(ductus SYSTEM PRIVATE ${HTTPLIB_INCLUDE_DIR})
pkg_check_modules(CPP_HTTPLIB REQUIRED cpp-httplib)
set_source_files_properties(ductus/studio/cmd_studio.cpp PROPERTIES COMPILE_OPTIONS "${CPP_HTTPLIB_CFLAGS}")
target_link_libraries(ductus PRIVATE ${CPP_HTTPLIB_LINK_LIBRARIES})
file(GLOB DUCTUS_STUDIO_WEB CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/studio/web/*)
set(DUCTUS_STUDIO_ASSETS ${CMAKE_CURRENT_BINARY_DIR}/studio_assets.cpp)
add_custom_command(OUTPUT ${DUCTUS_STUDIO_ASSETS}
  COMMAND ${CMAKE_COMMAND} -DOUT=${DUCTUS_STUDIO_ASSETS} -DDIR=${CMAKE_CURRENT_SOURCE_DIR}/studio/web -P ${CMAKE_CURRENT_SOURCE_DIR}/studio/embed.cmake
  DEPENDS ${DUCTUS_STUDIO_WEB} ${CMAKE_CURRENT_SOURCE_DIR}/studio/embed.cmake
  COMMENT "Embedding the studio web files" VERBATIM)
target_sources(ductus PRIVATE ${DUCTUS_STUDIO_ASSETS})

# --- man pages and completions (issue 23), generated from the CLI's own definitions ---------------
set(DUCTUS_DOCS_DIR ${CMAKE_CURRENT_BINARY_DIR}/generated-docs)
add_custom_command(OUTPUT ${DUCTUS_DOCS_DIR}/stamp
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${DUCTUS_DOCS_DIR}/man1
  COMMAND ${CMAKE_COMMAND} -E make_directory ${DUCTUS_DOCS_DIR}/man1 ${DUCTUS_DOCS_DIR}/completions
  COMMAND $<TARGET_FILE:ductus> generate-docs --man ${DUCTUS_DOCS_DIR}/man1
    --bash ${DUCTUS_DOCS_DIR}/completions/ductus --zsh ${DUCTUS_DOCS_DIR}/completions/_ductus
  COMMAND ${CMAKE_COMMAND} -E touch ${DUCTUS_DOCS_DIR}/stamp
  DEPENDS ductus COMMENT "Generating the man pages and shell completions" VERBATIM)
add_custom_target(ductus_docs ALL DEPENDS ${DUCTUS_DOCS_DIR}/stamp)

install(TARGETS ductus RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)
install(DIRECTORY ${DUCTUS_DOCS_DIR}/man1/ DESTINATION ${CMAKE_INSTALL_MANDIR}/man1 COMPONENT runtime)
install(FILES ${DUCTUS_DOCS_DIR}/completions/ductus DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions COMPONENT runtime)
install(FILES ${DUCTUS_DOCS_DIR}/completions/_ductus DESTINATION ${CMAKE_INSTALL_DATADIR}/zsh/vendor-completions COMPONENT runtime)
