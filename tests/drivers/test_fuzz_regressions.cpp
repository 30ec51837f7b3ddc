// Inputs found by the fuzz targets (tests/fuzz, docs/fuzzing.md), kept as regression tests.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "ductus/drivers/journal.hpp"
#include "ductus/drivers/tablet_evemu.hpp"
#include "ductus/planner/errors.hpp"

using namespace ductus;
using namespace ductus::drivers;
using Catch::Matchers::Contains;

namespace {

std::string error_of(const std::string& text) {
    try {
        (void)parse_evemu(text, "fuzz.evemu");
    } catch (const InputError& e) {
        return e.what();
    }
    return "no error";
}

std::string journal_error(const std::string& records) {
    // (Not run_command.hpp's TempDir: this file is also built into build-fuzz's fuzz_regressions.)
    const std::string path = (std::filesystem::temp_directory_path() / ("ductus-fuzz-" + std::to_string(std::random_device{}()) + ".journal")).string();
    struct Remove {
        std::string p;
        ~Remove() { std::filesystem::remove(p); }
    } remove{path};
    std::ofstream(path) << R"({"format":"ductus-journal","version":1,"protocol":"grbl","lines":["G21","G0 X1","M5"]})" << "\n"
                        << records;
    try {
        (void)read_journal(path);
    } catch (const InputError& e) {
        return e.what();
    } catch (const std::exception& e) {
        return std::string("not an InputError: ") + e.what();
    }
    return "no error";
}

}  // namespace

TEST_CASE("fuzz: evemu event times beyond the int64 microsecond range are refused", "[fuzz][evemu]") {
    // fuzz_evemu: "E: 9999999999999999.000000 …" overflowed sec × 1e6 (signed overflow, UB).
    CHECK_THAT(error_of("E: 9999999999999999.000000 0000 0000 0\n"), Contains("fuzz.evemu:1") && Contains("out of range"));
    CHECK_THAT(error_of("E: 0.000000 0000 0000 0\nE: 9223372036854775807.999999 0000 0000 0\n"),
               Contains("fuzz.evemu:2") && Contains("out of range"));
    // The largest representable time still reads exactly.
    const EvemuRecording r = parse_evemu("E: 9223372036854.775807 0000 0000 0\n", "fuzz.evemu");
    REQUIRE(r.events.size() == 1);
    CHECK(r.events[0].time_us == 9223372036854775807LL);
}

TEST_CASE("fuzz: journal records with wrong types or indices beyond the program are InputErrors", "[fuzz][journal]") {
    // fuzz_journal: {"a":"x"} threw nlohmann's type_error out of read_journal (only parse errors were
    // caught), and {"stop":{"line":99}} was accepted and later indexed the program's states past the end.
    CHECK_THAT(journal_error("{\"a\":\"x\"}\n"), Contains("line 2") && Contains("'a' is not an integer"));
    CHECK_THAT(journal_error("{\"a\":0,\"s\":1}\n{\"a\":7}\n"), Contains("line 3") && Contains("outside the program's lines"));
    CHECK_THAT(journal_error("{\"a\":1,\"s\":0}\n"), Contains("'s' = 0 is outside"));
    CHECK_THAT(journal_error("{\"stop\":{\"line\":99}}\n"), Contains("'stop.line' = 99"));
    CHECK_THAT(journal_error("{\"stop\":5}\n"), Contains("'stop' is not an object"));
    CHECK_THAT(journal_error("{\"stop\":{\"line\":1,\"x\":\"a\"}}\n"), Contains("line 2") && !Contains("not an InputError"));
    CHECK_THAT(journal_error("[1]\n"), Contains("a record is a JSON object"));
    // A torn last line is still skipped, and good records still read.
    CHECK(journal_error("{\"a\":0,\"s\":2}\n{\"a\":1,") == "no error");
}
