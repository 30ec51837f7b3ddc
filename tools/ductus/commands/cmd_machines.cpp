// ductus machines [--json] [--show NAME|FILE]: the machine presets, or one profile in full.
#include <cstdio>
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "ductus/motion/machine.hpp"

namespace ductus::cli {
namespace {

struct MachinesOptions {
    bool json = false;
    std::string show;
};

void run_machines(const MachinesOptions& o) {
    if (!o.show.empty()) {
        std::cout << motion::machine_to_json(motion::load_machine(o.show)).dump(2) << "\n";
        return;
    }
    nlohmann::json list = nlohmann::json::array();
    for (const std::string& name : motion::preset_names()) {
        const motion::MachineProfile m = motion::preset(name);
        if (o.json) {
            list.push_back({{"name", m.name},
                            {"description", m.description},
                            {"dialect", motion::to_string(m.dialect)},
                            {"kinematics", motion::to_string(m.kinematics.kind)},
                            {"pen", motion::to_string(m.pen.kind)},
                            {"work_area_mm", {m.work_area.width(), m.work_area.height()}}});
        } else {
            std::printf("%-18s %-9s %-10s %6.0f x %-4.0f mm  %s\n", m.name.c_str(), std::string(motion::to_string(m.dialect)).c_str(),
                        std::string(motion::to_string(m.kinematics.kind)).c_str(), m.work_area.width(), m.work_area.height(),
                        m.description.c_str());
        }
    }
    if (o.json) std::cout << list.dump() << "\n";
}

void setup_machines(CLI::App& root) {
    auto opts = std::make_shared<MachinesOptions>();
    CLI::App* cmd = root.add_subcommand("machines", "List the machine presets (use NAME or a JSON profile with --machine)");
    cmd->add_flag("--json", opts->json, "Machine-readable list");
    cmd->add_option("--show", opts->show, "Print one profile (preset name or file) in full, as JSON");
    cmd->callback([opts] { run_machines(*opts); });
}

const CommandRegistration registration{60, &setup_machines};

}  // namespace
}  // namespace ductus::cli
