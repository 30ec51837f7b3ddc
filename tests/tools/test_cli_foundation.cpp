// End-to-end: the ductus binary's render, sample and --version.
#include <catch2/catch.hpp>

#include <cstdlib>

#include <pugixml.hpp>

#include "ductus/planner/plan_json.hpp"
#include "ductus/planner/trajectory.hpp"
#include "ductus/planner/trajectory_io.hpp"
#include "support/run_command.hpp"

using namespace ductus;
using namespace ductus::test;
using Catch::Matchers::Contains;

namespace {
const std::string kExample = std::string(DUCTUS_SOURCE_DATA_DIR) + "/examples/loops.plan.json";
}

TEST_CASE("ductus --version", "[cli]") {
    const auto r = run_ductus("--version");
    CHECK(r.exit_code == 0);
    CHECK(r.out.rfind(std::string("ductus ") + DUCTUS_VERSION_STRING + " (", 0) == 0);
    // The binary in its build folder reads the sources' data (installed, it reads PREFIX/share/ductus:
    // tests/install), and names it.
    CHECK_THAT(r.out, Contains(std::string("\ndata: ") + DUCTUS_SOURCE_DATA_DIR + " (source tree)\n"));
    // Built from a git checkout: the commit, in full.
    if (std::system(("git -C " + std::string(DUCTUS_SOURCE_DATA_DIR) + " rev-parse HEAD >/dev/null 2>&1").c_str()) == 0) {
        const auto at = r.out.find("\ncommit ");
        REQUIRE(at != std::string::npos);
        CHECK(r.out.substr(at + 8).find_first_not_of("0123456789abcdef") == 40);
    }
    ::setenv("DUCTUS_DATA_DIR", "/nonexistent/ductus-data", 1);  // ctest runs each test case in its own process
    const auto bad = run_ductus("--version", 30);
    ::unsetenv("DUCTUS_DATA_DIR");
    CHECK_THAT(bad.out, Contains("data: DUCTUS_DATA_DIR=/nonexistent/ductus-data is not a folder"));
}

TEST_CASE("render writes SVG that parses, with the trajectory and a speed plot", "[cli][render]") {
    TempDir dir;
    const auto r = run_ductus("render " + kExample + " -o " + dir.file("out.svg") + " --json");
    REQUIRE(r.exit_code == 0);
    pugi::xml_document doc;
    REQUIRE(doc.load_file(dir.file("out.svg").c_str()));
    CHECK(doc.child("svg"));
    CHECK(doc.select_nodes("//path").size() > 10);
    CHECK_THAT(slurp(dir.file("out.svg")), Contains("speed versus time"));
    CHECK_THAT(r.out, Contains("\"strokes\":28"));
}

TEST_CASE("render reads stdin and writes stdout", "[cli][render]") {
    const auto r = run_ductus("render - -o - < " + kExample);
    REQUIRE(r.exit_code == 0);
    pugi::xml_document doc;
    CHECK(doc.load_string(r.out.c_str()));
}

TEST_CASE("malformed plans exit 2 naming the field and leave no output", "[cli][render][errors]") {
    TempDir dir;
    {
        std::ofstream bad(dir.file("bad.json"));
        bad << R"({"format":"ductus-plan","version":1,"gestures":[{"targets":[[0,0],[1,1]],"strokes":[{"dt":0,"theta":4}]}]})";
    }
    for (const std::string cmd : {"render", "sample"}) {
        const auto r = run_ductus(cmd + " " + dir.file("bad.json") + " -o " + dir.file("out.file"));
        CHECK(r.exit_code == 2);
        CHECK_THAT(r.err, Contains("theta") && Contains("gesture 0") && Contains("stroke 0"));
        CHECK_FALSE(std::filesystem::exists(dir.file("out.file")));
    }
    const auto missing = run_ductus("render " + dir.file("nope.json") + " -o " + dir.file("out.svg"));
    CHECK(missing.exit_code == 2);
    CHECK_THAT(missing.err, Contains("nope.json"));
    const auto usage = run_ductus("render");
    CHECK(usage.exit_code == 2);
}

TEST_CASE("sample writes t,x,y,pen,vx,vy at multiples of 1/rate matching the closed form", "[cli][sample]") {
    TempDir dir;
    const auto r = run_ductus("sample " + kExample + " --rate 200 -o " + dir.file("t.csv"));
    REQUIRE(r.exit_code == 0);
    const std::string csv = slurp(dir.file("t.csv"));
    REQUIRE(csv.rfind("t,x,y,pen,vx,vy\n", 0) == 0);
    const Trajectory got = trajectory_from_csv(csv);
    const Plan plan = parse_plan(slurp(kExample));
    const Trajectory want = sample_plan(plan, 200.0);
    REQUIRE(got.samples.size() == want.samples.size());
    for (std::size_t i = 0; i < got.samples.size(); ++i) {
        CHECK(got.samples[i].t == want.samples[i].t);
        CHECK(got.samples[i].position == want.samples[i].position);
        CHECK(got.samples[i].velocity == want.samples[i].velocity);
    }
    const auto json = run_ductus("sample " + kExample + " --rate 50 -o " + dir.file("t.json"));
    REQUIRE(json.exit_code == 0);
    const auto doc = nlohmann::json::parse(slurp(dir.file("t.json")));
    CHECK(doc["format"] == "ductus-trajectory");
    CHECK(doc["samples"].size() > 100);
}

TEST_CASE("bench sigma prints samples_per_s", "[cli][bench]") {
    const auto r = run_ductus("bench sigma");
    REQUIRE(r.exit_code == 0);
    const auto doc = nlohmann::json::parse(r.out);
    CHECK(doc["samples_per_s"].get<double>() > 0.0);
}

TEST_CASE("an unknown command is named, exit 2", "[cli][errors]") {
    const auto r = run_ductus("frobnicate --json");
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Contains("unknown command 'frobnicate'") && Contains("ductus --help"));
    // Options before the command and known commands still go to CLI11.
    CHECK(run_ductus("--version").exit_code == 0);
}

TEST_CASE("an output path that is a folder, or in a missing folder, exits 2 naming it and writes nothing", "[cli][render][errors]") {
    TempDir dir;
    std::filesystem::create_directories(dir.file("out"));
    const auto folder = run_ductus("render " + kExample + " -o " + dir.file("out"));
    CHECK(folder.exit_code == 2);
    CHECK_THAT(folder.err, Contains(dir.file("out")) && Contains("is a directory"));
    CHECK(std::filesystem::is_empty(dir.file("out")));
    const auto missing = run_ductus("render " + kExample + " -o " + dir.file("nowhere/out.svg"));
    CHECK(missing.exit_code == 2);
    CHECK_THAT(missing.err, Contains("folder '") && Contains(dir.file("nowhere") + "' does not exist"));
    CHECK_FALSE(std::filesystem::exists(dir.file("nowhere")));
    // No temporary file left next to the folder either.
    std::size_t entries = 0;
    for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir.path())) ++entries;
    CHECK(entries == 1);
}
