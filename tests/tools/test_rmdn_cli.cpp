// End-to-end: ductus train dpp / stylise, byte-identical output per seed, clear errors for damaged
// models, and Ctrl-C writing a checkpoint that --resume continues.
#include <catch2/catch.hpp>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <thread>

#include "support/run_command.hpp"

using namespace ductus::test;
using Catch::Matchers::Contains;

namespace {

const std::string kLetter = std::string(DUCTUS_SHARED_DATA_DIR) + "/handwriting/jules/C.gml";
const std::string kOther = std::string(DUCTUS_SHARED_DATA_DIR) + "/handwriting/max/C.gml";
const std::string kTiny = " --augment 12 --layers 1 --hidden 16 --mixtures 3 --seq 10 --epochs 2 -q";

}  // namespace

TEST_CASE("train dpp and stylise from the command line, same seed, byte-identical plan", "[rmdn][cli]") {
    TempDir dir;
    const std::string model = dir.file("style.dpp");
    CommandResult r = run_ductus("train dpp " + kLetter + " -o " + model + kTiny + " --json");
    REQUIRE(r.exit_code == 0);
    CHECK_THAT(r.out, Contains("\"epochs_run\":2") && Contains("fnv1a64:"));
    r = run_ductus("stylise " + kOther + " --model " + model + " --seed 5 -o " + dir.file("a.json") + " --svg " + dir.file("a.svg"));
    REQUIRE(r.exit_code == 0);
    r = run_ductus("stylise " + kOther + " --model " + model + " --seed 5 -o " + dir.file("b.json"));
    REQUIRE(r.exit_code == 0);
    r = run_ductus("stylise " + kOther + " --model " + model + " --seed 6 --prime " + kLetter + " --bias 1 -o " + dir.file("c.json"));
    REQUIRE(r.exit_code == 0);
    const std::string a = slurp(dir.file("a.json"));
    CHECK_THAT(a, Contains("\"ductus-plan\""));
    CHECK(a == slurp(dir.file("b.json")));
    CHECK(a != slurp(dir.file("c.json")));
    CHECK_THAT(slurp(dir.file("a.svg")), Contains("<svg"));
    // The stylised plan is a valid plan for every other command.
    CHECK(run_ductus("render " + dir.file("a.json") + " -o " + dir.file("r.svg")).exit_code == 0);

    // Damaged models: exit 2, the file named, no output written.
    std::string bytes = slurp(model);
    {
        std::ofstream(dir.file("cut.dpp"), std::ios::binary) << bytes.substr(0, bytes.size() / 2);
        bytes[bytes.size() / 2] ^= 1;
        std::ofstream(dir.file("flip.dpp"), std::ios::binary) << bytes;
    }
    r = run_ductus("stylise " + kOther + " --model " + dir.file("cut.dpp") + " -o " + dir.file("x.json"));
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Contains("cut.dpp") && Contains("truncated at byte"));
    r = run_ductus("stylise " + kOther + " --model " + dir.file("flip.dpp") + " -o " + dir.file("x.json"));
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Contains("checksum mismatch"));
    CHECK_FALSE(std::filesystem::exists(dir.file("x.json")));
    r = run_ductus("train xyz " + kLetter + " -o " + dir.file("v.dpp"));
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Contains("'xyz'"));
}

TEST_CASE("Ctrl-C during training writes a checkpoint that --resume continues", "[rmdn][cli][signal]") {
    TempDir dir;
    const std::string model = dir.file("style.dpp");
    const std::string err = dir.file("train.err");
    const pid_t pid = ::fork();
    REQUIRE(pid >= 0);
    if (pid == 0) {
        const std::string cmd = std::string("exec ") + DUCTUS_BINARY + " train dpp " + kLetter + " -o " + model +
                                " --augment 40 --layers 1 --hidden 24 --mixtures 3 --seq 10 --epochs 100000 --patience 100000 -q 2>" + err;
        ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
        ::_exit(127);
    }
    // Wait (bounded) until training has started, i.e. the handler is installed, then interrupt.
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (slurp(err).find("Ctrl-C writes a checkpoint") == std::string::npos && std::chrono::steady_clock::now() < deadline)
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    ::kill(pid, SIGINT);
    int status = 0;
    pid_t done = 0;
    while ((done = ::waitpid(pid, &status, WNOHANG)) == 0 && std::chrono::steady_clock::now() < deadline + std::chrono::seconds(30))
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (done == 0) {
        ::kill(pid, SIGKILL);
        ::waitpid(pid, &status, 0);
        FAIL("training did not stop after SIGINT");
    }
    REQUIRE(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == 130);
    CHECK_THAT(slurp(err), Contains("checkpoint written to " + model + ".ckpt"));
    REQUIRE(std::filesystem::exists(model + ".ckpt"));
    CHECK_FALSE(std::filesystem::exists(model));
    const CommandResult r = run_ductus("train dpp " + kLetter + " -o " + model +
                                       " --augment 40 --layers 1 --hidden 24 --mixtures 3 --seq 10 --epochs 1 -q --json --resume " + model + ".ckpt");
    // A checkpoint taken after epoch 1 or later is already done with --epochs 1; either way a model appears.
    REQUIRE(r.exit_code == 0);
    CHECK(std::filesystem::exists(model));
}
