// End-to-end: `ductus studio` on an ephemeral loopback port, driven over HTTP: the page, the JSON
// API against the libraries' own results, validation errors and size limits, plotting to sim:grbl.
#include <catch2/catch.hpp>

#include <chrono>
#include <fstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "ductus/planner/plan_json.hpp"
#include "ductus/planner/rmdn_dpp.hpp"
#include "ductus/planner/rmdn_model.hpp"
#include "ductus/planner/trajectory.hpp"
#include "support/run_command.hpp"
#include "tools/studio_server.hpp"

using namespace ductus;
using namespace ductus::test;
using Catch::Matchers::Contains;
using nlohmann::json;

namespace {

/// A small untrained DPP (random weights): stylisation only needs a valid model.
std::string write_model(const TempDir& dir) {
    rmdn::Model m;
    m.shape = rmdn::Shape{5, 16, 2, 3};
    m.net = rmdn::Network<float>(m.shape);
    m.net.initialise(11);
    m.norm.dt_min = 0.05;
    m.norm.dt_max = 0.9;
    m.norm.theta_min = -0.7;
    m.norm.theta_max = 0.7;
    const std::string path = dir.file("tiny.dpp");
    std::ofstream(path, std::ios::binary) << rmdn::serialise_model(m);
    return path;
}

Plan zigzag(int n, double x0 = 60, double y0 = 80) {
    std::vector<Vec2> t;
    for (int i = 0; i < n; ++i) t.push_back({x0 + 8.0 * i, y0 + ((i % 2) ? 15.0 : 0.0)});
    Plan p;
    p.gestures.push_back(make_gesture(t, StrokeParams{0.4, 0.3}));
    return p;
}

json post(int port, const std::string& path, const json& body, int expect = 200) {
    const HttpResponse r = http_request(port, "POST", path, body.dump());
    INFO(path << " → " << r.status << " " << r.body);
    REQUIRE(r.status == expect);
    return json::parse(r.body);
}

json plot_until(int port, const std::vector<std::string>& states, double timeout_s) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    json s;
    while (std::chrono::steady_clock::now() < deadline) {
        s = json::parse(http_request(port, "GET", "/api/plot/status").body);
        for (const auto& want : states) {
            if (s["state"] == want) return s;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    FAIL("plot did not reach the expected state; last status " << s.dump());
    return s;
}

}  // namespace

TEST_CASE("studio serves its page and config, trajectory, stylise, compile and load match the libraries", "[studio]") {
    TempDir dir;
    const std::string model_path = write_model(dir);
    StudioProcess studio({"--model", model_path, "--machine", "grbl-servo", "--port", "sim:grbl", "--sim-speed", "0"});
    const int port = studio.port();

    const HttpResponse page = http_request(port, "GET", "/");
    CHECK(page.status == 200);
    CHECK_THAT(page.headers, Contains("text/html"));
    CHECK_THAT(page.body, Contains("ductus studio"));
    CHECK_THAT(page.body, Contains("/studio.js"));
    const HttpResponse js = http_request(port, "GET", "/studio.js");
    CHECK(js.status == 200);
    CHECK_THAT(js.body, Contains("/api/stylise"));
    CHECK(http_request(port, "GET", "/nope.html").status == 404);

    const json cfg = json::parse(http_request(port, "GET", "/api/config").body);
    REQUIRE(cfg["models"].size() == 1);
    CHECK(cfg["models"][0]["name"] == "tiny.dpp");
    CHECK(cfg["models"][0]["hidden"] == 16);
    CHECK(cfg["machine"]["name"] == "grbl-servo");
    CHECK(cfg["port"] == "sim:grbl");
    CHECK(cfg["limits"]["max_targets"] == 10000);

    const Plan plan = zigzag(6);
    SECTION("trajectory: the planner's samples at the requested rate") {
        const json r = post(port, "/api/trajectory", {{"plan", plan_to_json(plan)}, {"rate", 250}});
        const Trajectory ref = sample_plan(plan, 250.0);
        const json& t = r["trajectory"];
        REQUIRE(t["samples"] == ref.samples.size());
        REQUIRE(t["x"].size() == ref.samples.size());
        for (std::size_t k = 0; k < ref.samples.size(); k += 7) {
            CHECK(t["t"][k].get<double>() == Approx(ref.samples[k].t).margin(1e-4));
            CHECK(t["x"][k].get<double>() == Approx(ref.samples[k].position.x).margin(1e-4));
            CHECK(t["y"][k].get<double>() == Approx(ref.samples[k].position.y).margin(1e-4));
            CHECK(t["speed"][k].get<double>() == Approx(std::hypot(ref.samples[k].velocity.x, ref.samples[k].velocity.y)).margin(1e-4));
        }
        CHECK(t["max_speed"].get<double>() > 10.0);
    }
    SECTION("stylise: the model's prediction, same seed same plan, another seed another") {
        const json req{{"plan", plan_to_json(plan)}, {"model", "tiny.dpp"}, {"seed", 5}, {"bias", 0.2}};
        const json a = post(port, "/api/stylise", req);
        const json b = post(port, "/api/stylise", req);
        json req2 = req;
        req2["seed"] = 6;
        const json c = post(port, "/api/stylise", req2);
        CHECK(a["plan"] == b["plan"]);
        CHECK(a["plan"]["gestures"][0]["strokes"] != c["plan"]["gestures"][0]["strokes"]);
        CHECK(a["trajectory"]["x"] != c["trajectory"]["x"]);
        // Exactly what rmdn::stylise gives with the same model file and options.
        rmdn::Model m = rmdn::parse_model(slurp(model_path), model_path);
        rmdn::PredictOptions po;
        po.seed = 5;
        po.bias = 0.2;
        const Plan expect = rmdn::stylise(m, plan, po);
        CHECK(plan_from_json(a["plan"]) == expect);
        CHECK(expect.gestures[0].targets == plan.gestures[0].targets);
    }
    SECTION("compile: G-code and the motion report, within the work area") {
        const json r = post(port, "/api/compile", {{"plan", plan_to_json(plan)}});
        CHECK_THAT(r["text"].get<std::string>(), Contains("G1"));
        CHECK(r["report"]["duration_s"].get<double>() > 0.5);
        CHECK(r["estimated_s"].get<double>() == Approx(r["report"]["duration_s"].get<double>()));
        CHECK(r["report"]["machine"] == "grbl-servo");
        // Outside the work area: the envelope guard's message, as a 400.
        const json bad = post(port, "/api/compile", {{"plan", plan_to_json(zigzag(4, -500, -500))}}, 400);
        CHECK(bad["field"] == "plan");
    }
    SECTION("load: a GML drawing becomes a plan placed on the work area") {
        const std::string gml = slurp(std::string(DUCTUS_SHARED_DATA_DIR) + "/gml/lastOne.gml");
        const json r = post(port, "/api/load", {{"name", "lastOne.gml"}, {"text", gml}});
        CHECK(r["format"] == "gml");
        const Plan p = plan_from_json(r["plan"]);
        REQUIRE(!p.gestures.empty());
        const auto wa = cfg["machine"]["work_area"];
        for (const auto& g : p.gestures) {
            for (const auto& v : g.targets) {
                CHECK(v.x >= wa["min"][0].get<double>() - 20);
                CHECK(v.x <= wa["max"][0].get<double>() + 20);
            }
        }
        const json plan_back = post(port, "/api/load", {{"name", "x.json"}, {"text", serialize_plan(plan)}, {"format", "plan"}});
        CHECK(plan_from_json(plan_back["plan"]) == plan);
        CHECK(post(port, "/api/load", {{"text", "<svg"}, {"format", "svg"}}, 400)["field"] == "text");
    }
    SECTION("exports: canonical plan text and an SVG preview") {
        const HttpResponse r = http_request(port, "POST", "/api/export/plan", json{{"plan", plan_to_json(plan)}}.dump());
        CHECK(r.status == 200);
        CHECK(parse_plan(r.body) == plan);
        const HttpResponse s = http_request(port, "POST", "/api/export/svg", json{{"plan", plan_to_json(plan)}}.dump());
        CHECK(s.status == 200);
        CHECK_THAT(s.body, Contains("<svg"));
    }
    CHECK(studio.stop() == 0);  // SIGTERM: a clean exit
}

TEST_CASE("studio generates a tag from a shape and a style model, primed, as ductus generate does", "[studio][vtp]") {
    TempDir dir;
    const std::string letters = std::string(DUCTUS_SHARED_DATA_DIR) + "/handwriting/";
    const std::string vtp = dir.file("shapes.vtp"), dpp = write_model(dir);
    REQUIRE(run_ductus("train vtp " + letters + "jules/A.gml " + letters + "max/C.gml -o " + vtp +
                       " --augment 4 --layers 1 --hidden 16 --mixtures 3 --seq 10 --epochs 2 -q")
                .exit_code == 0);
    const std::string o_prime = letters + "max/O.gml", q_prime = letters + "max/Q.gml";
    StudioProcess studio({"--model", dpp, "--model", vtp, "--prime", o_prime, "--prime", q_prime, "--sim-speed", "0"});
    const int port = studio.port();
    const json cfg = json::parse(http_request(port, "GET", "/api/config").body);
    REQUIRE(cfg["models"].size() == 2);
    CHECK(cfg["models"][1]["kind"] == "vtp");

    const json req{{"vtp", "shapes.vtp"}, {"dpp", "tiny.dpp"}, {"targets", 30}, {"seed", 3}, {"bias", 0.5},
                   {"prime_vtp", {"O.gml", "Q.gml"}}, {"prime_dpp", "O.gml"}};
    const json a = post(port, "/api/generate", req);
    // The same tag as the command line's, for the same models, examples, seed and bias.
    REQUIRE(run_ductus("generate --vtp " + vtp + " --dpp " + dpp + " --targets 30 --seed 3 --bias 0.5 --prime-vtp " + o_prime + " " +
                       q_prime + " --prime-dpp " + o_prime + " -o " + dir.file("cli.json"))
                .exit_code == 0);
    CHECK(a["plan"] == json::parse(slurp(dir.file("cli.json"))));
    CHECK(a["trajectory"]["samples"].get<std::size_t>() > 10);
    CHECK(post(port, "/api/generate", req)["plan"] == a["plan"]);  // same seed, same tag
    json other = req;
    other["prime_vtp"] = {"Q.gml"};
    CHECK(post(port, "/api/generate", other)["plan"] != a["plan"]);  // the shape prime matters

    // Wrong kinds and names: a 400 naming the field.
    auto field = [&](const json& body) { return post(port, "/api/generate", body, 400)["field"].get<std::string>(); };
    CHECK(field({{"vtp", "tiny.dpp"}}) == "vtp");
    CHECK(field({{"dpp", "shapes.vtp"}}) == "dpp");
    CHECK(field({{"prime_vtp", {"nothing.gml"}}}) == "prime_vtp");
    CHECK(field({{"prime_vtp", "O.gml"}}) == "prime_vtp");
    CHECK(field({{"targets", 1}}) == "targets");
    CHECK(post(port, "/api/stylise", {{"plan", plan_to_json(zigzag(4))}, {"model", "shapes.vtp"}}, 400)["field"] == "model");
    CHECK(studio.stop() == 0);
}

TEST_CASE("studio refuses bad requests with a 400 naming the field and stays up", "[studio]") {
    TempDir dir;
    StudioProcess studio({"--model", write_model(dir), "--sim-speed", "0"});
    const int port = studio.port();
    const json plan = plan_to_json(zigzag(4));
    auto err = [&](const std::string& path, const std::string& body, int status = 400) {
        const HttpResponse r = http_request(port, "POST", path, body);
        INFO(path << " " << body.substr(0, 80) << " → " << r.status << " " << r.body.substr(0, 200));
        CHECK(r.status == status);
        const json j = json::parse(r.body);
        CHECK(j.contains("error"));
        return j["field"].get<std::string>();
    };
    CHECK(err("/api/trajectory", "{not json") == "body");
    CHECK(err("/api/trajectory", "[1,2]") == "body");
    CHECK(err("/api/trajectory", "{}") == "plan");
    CHECK(err("/api/trajectory", R"({"plan": 3})") == "plan");
    CHECK(err("/api/trajectory", R"({"plan": {"gestures": "x"}})") == "plan.gestures");
    CHECK(err("/api/trajectory", R"({"plan": {"gestures": [{"targets": [[0,0],[1,"a"]], "strokes": [{}]}]}})") == "plan");
    CHECK(err("/api/trajectory", json{{"plan", plan}, {"rate", "fast"}}.dump()) == "rate");
    CHECK(err("/api/trajectory", json{{"plan", plan}, {"rate", 1e9}}.dump()) == "rate");
    CHECK(err("/api/stylise", json{{"plan", plan}, {"seed", "x"}}.dump()) == "seed");
    CHECK(err("/api/stylise", json{{"plan", plan}, {"seed", -1}}.dump()) == "seed");
    CHECK(err("/api/stylise", json{{"plan", plan}, {"bias", -1}}.dump()) == "bias");
    CHECK(err("/api/stylise", json{{"plan", plan}, {"model", "missing.dpp"}}.dump()) == "model");
    CHECK(err("/api/stylise", json{{"plan", plan}, {"prime", "nothing"}}.dump()) == "prime");
    CHECK(err("/api/compile", json{{"plan", plan}, {"format", "pdf"}}.dump()) == "format");
    CHECK(err("/api/compile", json{{"plan", plan}, {"machine", "no-such-machine"}}.dump()) == "machine");
    // Machine profiles by path are not read on a page's behalf: presets only.
    CHECK(err("/api/compile", json{{"plan", plan}, {"machine", std::string(DUCTUS_SOURCE_DATA_DIR) + "/machines/grbl-z.json"}}.dump()) == "machine");
    CHECK(err("/api/load", R"({"text": 5})") == "text");
    CHECK(err("/api/load", R"({"text": "x", "format": "docx"})") == "format");
    // Sizes: 10 001 targets, a 5 MB body (400 from the API), a 12 MB body (refused by the server).
    {
        Plan big;
        std::vector<Vec2> t;
        for (int i = 0; i < 10'001; ++i) t.push_back({i * 0.01, 0.0});
        big.gestures.push_back(make_gesture(t));
        CHECK(err("/api/trajectory", json{{"plan", plan_to_json(big)}}.dump()) == "plan.gestures");
    }
    CHECK(err("/api/trajectory", json{{"plan", plan}, {"pad", std::string(5'000'000, 'x')}}.dump()) == "body");
    {
        // Declared larger than the server accepts at all: refused from the headers, before the body.
        const HttpResponse r = http_raw(port, "POST /api/trajectory HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n"
                                              "Content-Type: application/json\r\nContent-Length: 12000000\r\n\r\n");
        CHECK(r.status == 413);
        CHECK(json::parse(r.body)["field"] == "body");
    }
    CHECK(http_request(port, "POST", "/api/nothing", "{}").status == 404);
    CHECK(http_request(port, "POST", "/api/plot/pause", "{}").status == 409);  // nothing running
    // Still up and answering correctly.
    CHECK(http_request(port, "GET", "/api/config").status == 200);
    CHECK(http_request(port, "POST", "/api/trajectory", json{{"plan", plan}}.dump()).status == 200);
    CHECK(studio.stop() == 0);
}

TEST_CASE("studio plots to sim:grbl: to the end, and with pause, resume and abort", "[studio][plot]") {
    SECTION("to the end, as fast as the simulator goes") {
        StudioProcess studio({"--port", "sim:grbl", "--sim-speed", "0"});
        const int port = studio.port();
        const json started = post(port, "/api/plot/start", {{"plan", plan_to_json(zigzag(5))}});
        CHECK(started["total"].get<int>() > 5);
        const json s = plot_until(studio.port(), {"done", "failed", "aborted"}, 60);
        CHECK(s["state"] == "done");
        CHECK(s["acked"] == s["total"]);
        CHECK(s["fraction"].get<double>() == Approx(1.0));
        CHECK(s["errors"] == 0);
        CHECK(studio.stop() == 0);
    }
    SECTION("in real time: pause holds, resume continues, abort stops safely") {
        StudioProcess studio({"--port", "sim:grbl", "--sim-speed", "1"});
        const int port = studio.port();
        post(port, "/api/plot/start", {{"plan", plan_to_json(zigzag(12))}});
        plot_until(port, {"running"}, 20);
        CHECK(post(port, "/api/plot/start", {{"plan", plan_to_json(zigzag(3))}}, 409)["field"] == "plot");  // one at a time
        post(port, "/api/plot/pause", json::object());
        plot_until(port, {"paused"}, 20);
        std::this_thread::sleep_for(std::chrono::milliseconds(300));
        const json still = json::parse(http_request(port, "GET", "/api/plot/status").body);
        CHECK(still["state"] == "paused");  // held until told otherwise
        CHECK_THAT(still["device_state"].get<std::string>(), Contains("Hold"));
        post(port, "/api/plot/resume", json::object());
        plot_until(port, {"running"}, 20);
        post(port, "/api/plot/abort", json::object());
        const json s = plot_until(port, {"aborted", "failed", "done"}, 30);
        CHECK(s["state"] == "aborted");
        CHECK(s["acked"].get<int>() < s["total"].get<int>());
        CHECK(studio.stop() == 0);
    }
}

TEST_CASE("studio plots set-points to sim:arm for an arm", "[studio][plot]") {
    StudioProcess studio({"--machine", "scara", "--port", "sim:arm", "--sim-speed", "0"});
    const json started = post(studio.port(), "/api/plot/start", {{"plan", plan_to_json(zigzag(5, -20, 120))}});
    CHECK(started["total"].get<int>() > 50);  // set-points at the machine's rate
    const json s = plot_until(studio.port(), {"done", "failed", "aborted"}, 60);
    CHECK(s["state"] == "done");
    CHECK(s["acked"] == s["total"]);
    CHECK(s["errors"] == 0);
    CHECK(studio.stop() == 0);
}

TEST_CASE("studio listens on loopback only unless --allow-remote", "[studio][cli]") {
    const auto r = run_ductus("studio --listen 0.0.0.0:0", 20);
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Contains("--allow-remote"));
    const auto bad = run_ductus("studio --listen nonsense", 20);
    CHECK(bad.exit_code == 2);
    CHECK_THAT(bad.err, Contains("HOST:PORT"));
}

TEST_CASE("fuzz: a request whose error message quotes bytes that are not UTF-8 still gets its 400", "[studio][fuzz]") {
    // fuzz_studio_api: the JSON reply quoting the client's bytes (here nlohmann's parse error, "last
    // read: '\x81'") threw type_error 316 from dump() outside handle()'s try: std::terminate in the server.
    StudioProcess studio({"--sim-speed", "0"});
    const int port = studio.port();
    for (const std::string& body : {std::string("{\"a\": \x81}"), std::string("{\"name\": \"\xff\xfe.svg\", \"text\": \"<svg\"}")}) {
        const HttpResponse r = http_request(port, "POST", body.find("name") != std::string::npos ? "/api/load" : "/api/trajectory", body);
        CHECK(r.status == 400);
        const json j = json::parse(r.body);
        CHECK(j.contains("error"));
    }
    CHECK(http_request(port, "GET", "/api/config").status == 200);  // still up
}

TEST_CASE("fuzz: a drawing that lasts hours is refused, not compiled for minutes", "[studio][fuzz]") {
    // fuzz_studio_api (session 3): one stroke of dt 4·10⁴ s made /api/export/svg and /api/compile
    // sample hours of motion (44 s of CPU for one request, holding a worker).
    StudioProcess studio({"--sim-speed", "0"});
    const int port = studio.port();
    const std::string plan = R"({"plan": {"gestures": [{"targets": [[0, 0], [12, 8], [6, 14]], "strokes": [{"dt": 0.4, "theta": 0.2}, {"dt": 4E4, "theta": 0.3}]}]}})";
    for (const char* path : {"/api/compile", "/api/export/svg", "/api/trajectory", "/api/export/plan"}) {
        const HttpResponse r = http_request(port, "POST", path, plan);
        INFO(path << ": " << r.body);
        CHECK(r.status == 400);
        CHECK_THAT(r.body, Contains("lasts") && Contains("600 s"));
    }
    const std::string ok = R"({"plan": {"gestures": [{"targets": [[0, 0], [12, 8], [6, 14]], "strokes": [{"dt": 0.4, "theta": 0.2}, {"dt": 0.5, "theta": 0.3}]}]}})";
    CHECK(http_request(port, "POST", "/api/export/svg", ok).status == 200);
    CHECK(http_request(port, "GET", "/api/config").status == 200);
}
