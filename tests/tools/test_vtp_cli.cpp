// End-to-end: ductus train vtp / generate, byte-identical tags per seed, style mixing by priming,
// and clear errors for models of the wrong kind or damaged files.
#include <catch2/catch.hpp>

#include <fstream>

#include "support/run_command.hpp"

using namespace ductus::test;
using Catch::Matchers::Contains;

namespace {

const std::string kDir = std::string(DUCTUS_SHARED_DATA_DIR) + "/handwriting/";
const std::string kTiny = " --augment 6 --layers 1 --hidden 16 --mixtures 3 --seq 10 --epochs 2 -q";

}  // namespace

TEST_CASE("train vtp and generate from the command line: same seed, byte-identical tag", "[rmdn][vtp][cli]") {
    TempDir dir;
    const std::string vtp = dir.file("shapes.vtp"), dpp = dir.file("style.dpp");
    const std::string letters = kDir + "jules/A.gml " + kDir + "jules/B.gml " + kDir + "max/C.gml";
    CommandResult r = run_ductus("train vtp " + letters + " -o " + vtp + kTiny + " --json");
    REQUIRE(r.exit_code == 0);
    CHECK_THAT(r.out, Contains("\"epochs_run\":2") && Contains("fnv1a64:"));
    r = run_ductus("train dpp " + kDir + "jules/A.gml -o " + dpp + kTiny);
    REQUIRE(r.exit_code == 0);
    const std::string base = "generate --vtp " + vtp + " --dpp " + dpp + " --targets 30 ";
    r = run_ductus(base + "--seed 3 -o " + dir.file("a.json") + " --svg " + dir.file("a.svg") + " --json");
    REQUIRE(r.exit_code == 0);
    CHECK_THAT(r.out, Contains("\"gestures\":") && Contains("\"targets_sampled\":30"));
    REQUIRE(run_ductus(base + "--seed 3 -o " + dir.file("b.json")).exit_code == 0);
    REQUIRE(run_ductus(base + "--seed 4 -o " + dir.file("c.json")).exit_code == 0);
    REQUIRE(run_ductus(base + "--seed 3 --bias 1 --prime-vtp " + kDir + "max/O.gml --prime-dpp " + kDir + "jules/O.gml -o " +
                       dir.file("d.json"))
                .exit_code == 0);
    // Several examples prime the shape model as one chain (like training): a different tag again.
    REQUIRE(run_ductus(base + "--seed 3 --bias 1 --prime-vtp " + kDir + "max/O.gml " + kDir + "max/Q.gml --prime-dpp " + kDir +
                       "jules/O.gml -o " + dir.file("e.json"))
                .exit_code == 0);
    const std::string a = slurp(dir.file("a.json"));
    CHECK_THAT(a, Contains("\"ductus-plan\""));
    CHECK(a == slurp(dir.file("b.json")));
    CHECK(a != slurp(dir.file("c.json")));
    CHECK(a != slurp(dir.file("d.json")));
    CHECK(slurp(dir.file("e.json")) != slurp(dir.file("d.json")));
    CHECK_THAT(slurp(dir.file("e.json")), Contains("\"ductus-plan\""));
    CHECK_THAT(slurp(dir.file("a.svg")), Contains("<svg"));
    // The generated plan is a valid plan for every other command.
    CHECK(run_ductus("render " + dir.file("d.json") + " -o " + dir.file("r.svg")).exit_code == 0);

    // Wrong kinds: exit 2, naming the file and what is wrong; no output written.
    r = run_ductus("generate --vtp " + dpp + " --dpp " + dpp + " --targets 30 -o " + dir.file("x.json"));
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Contains("style.dpp") && Contains("'dpp' model; a 'vtp' model is needed"));
    r = run_ductus("generate --vtp " + vtp + " --dpp " + vtp + " --targets 30 -o " + dir.file("x.json"));
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Contains("'vtp' model; a 'dpp' model is needed"));
    r = run_ductus("stylise " + kDir + "max/C.gml --model " + vtp + " -o " + dir.file("x.json"));
    CHECK(r.exit_code == 2);
    // Truncated VTP.
    const std::string bytes = slurp(vtp);
    std::ofstream(dir.file("cut.vtp"), std::ios::binary) << bytes.substr(0, bytes.size() - 100);
    r = run_ductus("generate --vtp " + dir.file("cut.vtp") + " --dpp " + dpp + " --targets 30 -o " + dir.file("x.json"));
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Contains("cut.vtp") && Contains("truncated at byte"));
    CHECK_FALSE(std::filesystem::exists(dir.file("x.json")));
}

TEST_CASE("train vtp --from fine-tunes a shape model on one writer's letters, keeping its architecture", "[rmdn][vtp][cli]") {
    TempDir dir;
    const std::string base = dir.file("shapes.vtp"), jules = dir.file("jules.vtp");
    REQUIRE(run_ductus("train vtp " + kDir + "jules/A.gml " + kDir + "max/B.gml -o " + base + kTiny).exit_code == 0);
    // The architecture options are the base model's: --hidden 8 here is not applied.
    CommandResult r = run_ductus("train vtp " + kDir + "jules/C.gml " + kDir + "jules/D.gml --from " + base + " -o " + jules +
                                 " --augment 6 --hidden 8 --seq 10 --epochs 3 -q --json");
    INFO(r.err);
    REQUIRE(r.exit_code == 0);
    CHECK_THAT(r.out, Contains("\"epochs_run\":3"));
    CHECK_THAT(slurp(jules), Contains("\"hidden\": 16"));
    CHECK(slurp(jules) != slurp(base));
    // Fine-tuning is for shape models; a DPP file is refused by kind.
    const std::string dpp = dir.file("style.dpp");
    REQUIRE(run_ductus("train dpp " + kDir + "jules/A.gml -o " + dpp + kTiny).exit_code == 0);
    r = run_ductus("train vtp " + kDir + "jules/C.gml --from " + dpp + " -o " + dir.file("x.vtp") + kTiny);
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Contains("dpp"));
    r = run_ductus("train dpp " + kDir + "jules/C.gml --from " + base + " -o " + dir.file("y.dpp") + kTiny);
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Contains("--from"));
}

TEST_CASE("train vtp has a style code by default, --no-style-code trains state-only priming, and generate primes either", "[rmdn][vtp][cli]") {
    TempDir dir;
    const std::string letters = kDir + "jules/A.gml " + kDir + "jules/B.gml " + kDir + "max/C.gml";
    const std::string coded = dir.file("coded.vtp"), plain = dir.file("plain.vtp"), dpp = dir.file("s.dpp");
    REQUIRE(run_ductus("train vtp " + letters + " -o " + coded + kTiny).exit_code == 0);
    REQUIRE(run_ductus("train vtp " + letters + " -o " + plain + kTiny + " --no-style-code").exit_code == 0);
    CHECK_THAT(slurp(coded), Contains("\"style\": 6") && Contains("\"style_code\"") && Contains("\"inputs\": 9"));
    CHECK_THAT(slurp(plain), Contains("\"style\": 0") && Contains("\"inputs\": 3"));
    REQUIRE(run_ductus("train dpp " + kDir + "jules/A.gml -o " + dpp + kTiny).exit_code == 0);
    for (const std::string& vtp : {coded, plain}) {
        const CommandResult g = run_ductus("generate --vtp " + vtp + " --dpp " + dpp + " --prime-vtp " + kDir + "max/D.gml " + kDir +
                                           "max/E.gml --prime-dpp " + kDir + "max/F.gml --targets 20 --seed 3 -o " + dir.file("tag.json"));
        CHECK(g.exit_code == 0);
    }
    CommandResult r = run_ductus("train dpp " + kDir + "jules/A.gml -o " + dir.file("x.dpp") + kTiny + " --no-style-code");
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Contains("--no-style-code: the style code is a vtp input"));
    r = run_ductus("train vtp " + kDir + "jules/C.gml --from " + coded + " -o " + dir.file("y.vtp") + kTiny + " --no-style-code");
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Contains("the architecture, style code included, is the base model's"));
    // Fine-tuning keeps the base's style code.
    REQUIRE(run_ductus("train vtp " + kDir + "jules/C.gml --from " + coded + " -o " + dir.file("z.vtp") + kTiny).exit_code == 0);
    CHECK_THAT(slurp(dir.file("z.vtp")), Contains("\"style\": 6"));
}
