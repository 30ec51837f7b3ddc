// ductus studio [--model STYLE.dpp …] [--machine M] [--port P|sim:grbl] [--listen 127.0.0.1:8080]:
// a local web page to place virtual targets, see the stylised trajectory and its speed update live,
// and send it to the plotter. The HTTP layer is here; the API is studio_api.cpp.
#include <pthread.h>

#include <csignal>
#include <filesystem>
#include <iostream>
#include <memory>
#include <thread>

#include <httplib.h>

#include "command.hpp"
#include "ductus/planner/errors.hpp"
#include "inputs.hpp"
#include "io.hpp"
#include "studio_api.hpp"

namespace ductus::cli {
namespace {

struct StudioOptions {
    std::vector<std::string> models;
    std::vector<std::string> primes;
    std::string machine = "grbl-servo";
    std::string port = "sim:grbl";
    std::string listen = "127.0.0.1:8080";
    double sim_speed = 1.0;
    bool allow_remote = false;
};

struct ListenAddress {
    std::string host;
    int port = 0;
};

ListenAddress parse_listen(const std::string& s) {
    const auto colon = s.rfind(':');
    if (colon == std::string::npos || colon == 0) throw InputError("--listen '" + s + "': expected HOST:PORT, e.g. 127.0.0.1:8080");
    ListenAddress a;
    a.host = s.substr(0, colon);
    if (a.host.size() >= 2 && a.host.front() == '[' && a.host.back() == ']') a.host = a.host.substr(1, a.host.size() - 2);
    const std::string port = s.substr(colon + 1);
    char* end = nullptr;
    const long p = std::strtol(port.c_str(), &end, 10);
    if (port.empty() || *end != '\0' || p < 0 || p > 65535) throw InputError("--listen '" + s + "': port must be 0…65535 (0 = any free port)");
    a.port = static_cast<int>(p);
    return a;
}

bool is_loopback(const std::string& host) { return host == "localhost" || host == "::1" || host.starts_with("127."); }

std::string stem(const std::string& path) { return std::filesystem::path(path).filename().string(); }

void run_studio(const StudioOptions& o) {
    const ListenAddress addr = parse_listen(o.listen);
    if (!is_loopback(addr.host)) {
        if (!o.allow_remote) {
            throw InputError("--listen " + o.listen + ": not a loopback address; the studio drives a plotter and has no "
                             "authentication, so listening on the network needs --allow-remote");
        }
        std::cerr << "ductus studio: WARNING: listening on " << o.listen
                  << ": anyone who can reach this address can drive the plotter (no authentication)\n";
    }
    if (o.sim_speed < 0) throw InputError("--sim-speed must be ≥ 0");

    StudioConfig config;
    config.machine = motion::load_machine(o.machine);
    config.port = o.port;
    config.sim_speed = o.sim_speed;
    for (const auto& path : o.models) {
        auto model = std::make_shared<rmdn::Model>(rmdn::parse_model(read_input(path), path));
        if (model->kind != "dpp" && model->kind != "vtp")
            throw InputError(path + ": a '" + model->kind + "' model; the studio takes style (dpp) and shape (vtp) models");
        config.models.push_back({stem(path), std::move(model)});
    }
    for (const auto& path : o.primes) config.primes.push_back({stem(path), load_plan_input(path)});
    StudioApi api(std::move(config));

    httplib::Server server;
    // Bodies a little over the API's limit still reach it, so it can answer with a JSON 400.
    server.set_payload_max_length(2 * kStudioMaxBodyBytes);
    auto handler = [&api](const httplib::Request& req, httplib::Response& res) {
        StudioReply r = api.handle(req.method, req.path, req.body);
        res.status = r.status;
        res.set_header("Cache-Control", "no-store");
        res.set_content(std::move(r.body), r.content_type.c_str());
    };
    server.Get(".*", handler);
    server.Post(".*", handler);
    server.set_error_handler([](const httplib::Request&, httplib::Response& res) {
        if (!res.body.empty()) return;
        const std::string msg = res.status == 413 ? "request body too large" : "HTTP error " + std::to_string(res.status);
        res.set_content(nlohmann::json{{"error", msg}, {"field", "body"}}.dump(), "application/json");
    });
    server.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr) {
        res.status = 500;
        res.set_content(R"({"error":"internal error","field":""})", "application/json");
    });

    int port = addr.port;
    if (port == 0) {
        port = server.bind_to_any_port(addr.host);
        if (port < 0) throw WorkError("--listen " + o.listen + ": cannot bind");
    } else if (!server.bind_to_port(addr.host, port)) {
        throw WorkError("--listen " + o.listen + ": cannot bind (in use, or not an address of this machine)");
    }

    // Ctrl-C and SIGTERM go to one thread that stops the server; the workers never see them.
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &set, nullptr);
    std::atomic<bool> done{false};
    std::thread stopper([&] {
        timespec tick{0, 200'000'000};
        while (!done.load()) {
            if (sigtimedwait(&set, nullptr, &tick) > 0) {
                std::cerr << "ductus studio: stopping\n";
                api.shutdown();
                server.stop();
                return;
            }
        }
    });

    const std::string shown_host = addr.host.find(':') != std::string::npos ? "[" + addr.host + "]" : addr.host;
    std::cout << "ductus studio: http://" << shown_host << ":" << port << "/" << std::endl;
    std::cerr << "ductus studio: " << api.config().models.size() << " model(s), machine " << api.config().machine.name << ", port "
              << api.config().port << "; Ctrl-C stops\n";
    const bool ok = server.listen_after_bind();
    done = true;
    stopper.join();
    api.shutdown();
    pthread_sigmask(SIG_UNBLOCK, &set, nullptr);
    if (!ok) throw WorkError("the studio's server stopped unexpectedly");
}

void setup_studio(CLI::App& root) {
    auto o = std::make_shared<StudioOptions>();
    CLI::App* cmd = root.add_subcommand("studio", "A local web page: place targets, see the stylised trajectory and its speed live, "
                                                  "export or plot it (docs/studio.md)");
    cmd->add_option("--model", o->models, "Models the page can choose from: style models (.dpp, ductus train dpp) stylise and generate, shape models (.vtp, ductus train vtp) generate new tags");
    cmd->add_option("--prime", o->primes, "Priming example(s): plan or drawing files the page can choose from");
    cmd->add_option("-m,--machine", o->machine, "Machine preset or profile JSON (work area, compile, plot)")->capture_default_str();
    cmd->add_option("-p,--port", o->port, "Where Plot streams: serial port, pty, tcp://host:port, sim:grbl or sim:ebb")->capture_default_str();
    cmd->add_option("--listen", o->listen, "HOST:PORT to serve on (port 0: any free port, printed on stdout)")->capture_default_str();
    cmd->add_flag("--allow-remote", o->allow_remote, "Allow a non-loopback --listen address (no authentication!)");
    cmd->add_option("--sim-speed", o->sim_speed, "Simulated devices: virtual seconds per wall second (0 = as fast as possible)")
        ->capture_default_str();
    cmd->callback([o] { run_studio(*o); });
}

const CommandRegistration registration{95, &setup_studio};

}  // namespace
}  // namespace ductus::cli
