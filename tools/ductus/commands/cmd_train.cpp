// ductus train dpp|vtp EXAMPLES… -o MODEL: learn a drawing style (dpp: the dynamic-parameter
// predictor) or a hand's shapes (vtp: the virtual-target predictor) from example plans or drawings
// plus augmentation. Ctrl-C writes a checkpoint and exits cleanly.
#include <atomic>
#include <chrono>
#include <algorithm>
#include <csignal>
#include <filesystem>
#include <cstdio>
#include <iostream>
#include <memory>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "ductus/planner/augment.hpp"
#include "ductus/planner/errors.hpp"
#include "ductus/planner/rmdn_dpp.hpp"
#include "ductus/planner/rmdn_model.hpp"
#include "ductus/planner/rmdn_vtp.hpp"
#include "inputs.hpp"
#include "io.hpp"

namespace ductus::cli {
namespace {

std::atomic<bool> g_interrupted{false};
static_assert(std::atomic<bool>::is_always_lock_free, "the SIGINT handler needs a lock-free flag");
extern "C" void on_train_sigint(int) { g_interrupted.store(true); }

struct TrainOptions {
    std::string kind;
    std::vector<std::string> examples;
    std::string output;
    std::size_t augment = 2000;
    double offset = 0.002;  // vtp: target offsets, share of the example's bounding-box diagonal
    std::size_t chain = 4;  // vtp: examples per training sequence, from one folder (one hand)
    int layers = 2, hidden = 400, mixtures = 20;
    rmdn::TrainConfig config;
    std::string resume;
    std::string from;  // vtp: fine-tune this trained model on the examples (few-shot style)
    bool no_style_code = false;  // vtp: state-only priming (no style-code inputs)
    bool json = false;
    bool quiet = false;
};

// Restores the previous SIGINT disposition when training ends, however it ends.
class SigintGuard {
public:
    SigintGuard() {
        g_interrupted = false;
        previous_ = std::signal(SIGINT, on_train_sigint);
    }
    ~SigintGuard() { std::signal(SIGINT, previous_); }
    SigintGuard(const SigintGuard&) = delete;
    SigintGuard& operator=(const SigintGuard&) = delete;

private:
    void (*previous_)(int) = SIG_DFL;
};

void run_train(const TrainOptions& o) {
    if (o.kind != "dpp" && o.kind != "vtp")
        throw InputError("train: the kind is 'dpp' (dynamic-parameter predictor) or 'vtp' (virtual-target predictor); got '" + o.kind + "'");
    const bool vtp = o.kind == "vtp";
    std::vector<Plan> plans;
    // vtp: examples grouped by folder (a writer's letters live in one folder), in order of appearance.
    std::vector<std::string> folders;
    std::vector<std::vector<Plan>> groups;
    for (std::size_t i = 0; i < o.examples.size(); ++i) {
        const Plan example = load_plan_input(o.examples[i]);
        if (stroke_count(example) == 0) throw InputError(o.examples[i] + ": the drawing has no strokes");
        auto more = vtp ? rmdn::augment_targets(example, o.augment, o.offset, o.config.seed + 1000003ULL * (i + 1))
                        : augment(example, o.augment, o.config.seed + 1000003ULL * (i + 1));
        more.insert(more.begin(), example);
        if (vtp) {
            const std::string folder = std::filesystem::path(o.examples[i]).parent_path().string();
            auto at = std::find(folders.begin(), folders.end(), folder);
            if (at == folders.end()) {
                folders.push_back(folder);
                groups.emplace_back();
                at = folders.end() - 1;
            }
            auto& g = groups[static_cast<std::size_t>(at - folders.begin())];
            g.insert(g.end(), more.begin(), more.end());
        }
        plans.insert(plans.end(), std::make_move_iterator(more.begin()), std::make_move_iterator(more.end()));
    }
    std::optional<rmdn::Model> resume, from;
    if (!o.resume.empty()) resume = rmdn::parse_model(read_input(o.resume), o.resume, o.kind);
    if (!o.from.empty()) {
        if (!vtp) throw InputError("--from: fine-tuning is for vtp models (a DPP learns a style from one example as it is)");
        if (!o.resume.empty()) throw InputError("--from and --resume: give one (a checkpoint already holds its starting point)");
        from = rmdn::parse_model(read_input(o.from), o.from, "vtp");
    }
    if (!vtp && o.no_style_code) throw InputError("--no-style-code: the style code is a vtp input; a dpp has none");
    if (from && o.no_style_code) throw InputError("--no-style-code with --from: the architecture, style code included, is the base model's");
    const int style = vtp && !o.no_style_code ? rmdn::kStyleFeatures : 0;
    const rmdn::Shape shape{vtp ? 3 + style : 5, o.hidden, o.layers, o.mixtures, vtp, style};
    ProgressBar bar("train", !o.quiet && ::isatty(STDERR_FILENO));
    auto progress = [&](const rmdn::EpochReport& r) {
        char detail[200];
        char which[48] = "";
        if (r.trial > 0) std::snprintf(which, sizeof which, "initialisation %d/%d  ", r.trial, r.trials);
        const int of = r.trial > 0 ? r.trial_epochs : r.epochs;
        if (std::isfinite(r.validation_loss))
            std::snprintf(detail, sizeof detail, "%sepoch %d/%d  train %.4f  val %.4f", which, r.epoch, of, r.train_loss, r.validation_loss);
        else
            std::snprintf(detail, sizeof detail, "%sepoch %d/%d  train %.4f", which, r.epoch, of, r.train_loss);
        // The whole: every trial's epochs, then the chosen one's remaining epochs.
        const double trial_work = static_cast<double>(r.trials) * r.trial_epochs;
        const double total = std::max(1.0, trial_work + r.epochs - r.trial_epochs);
        const double at = r.trial > 0 ? static_cast<double>(r.trial - 1) * r.trial_epochs + r.epoch - 1 + r.fraction
                                      : trial_work + r.epoch - 1 + r.fraction - r.trial_epochs;
        bar.update(std::clamp(at / total, 0.0, 1.0), detail);
    };
    std::vector<std::size_t> code_points;  // vtp: each chain's prefix whose style code conditions it
    const std::vector<std::vector<rmdn::VtpPoint>> chains = vtp ? rmdn::make_chains(groups, o.chain, o.config.seed + 17, &code_points)
                                                                 : std::vector<std::vector<rmdn::VtpPoint>>{};
    const std::size_t sequences = vtp ? chains.size() : plans.size();
    const auto t0 = std::chrono::steady_clock::now();
    rmdn::DppTraining result;
    {
        SigintGuard guard;
        std::size_t strokes = 0;
        for (const Plan& p : plans) strokes += stroke_count(p);
        std::cerr << "ductus: training on " << sequences << " sequences (" << strokes << " strokes, " << o.examples.size()
                  << " examples); Ctrl-C writes a checkpoint\n";
        result = from ? rmdn::adapt_vtp(*from, chains, o.config, progress, &g_interrupted, code_points)
                 : vtp ? rmdn::train_vtp_points(chains, shape, o.config, progress, &g_interrupted, resume ? &*resume : nullptr, code_points)
                       : rmdn::train_dpp(plans, shape, o.config, progress, &g_interrupted, resume ? &*resume : nullptr);
    }
    bar.finish();
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!result.finished) {
        const std::string checkpoint = (o.output == "-" ? std::string(vtp ? "shapes.vtp" : "style.dpp") : o.output) + ".ckpt";
        write_output(checkpoint, rmdn::serialise_model(result.model));
        std::cerr << "ductus: interrupted after " << result.model.checkpoint->epoch << " complete epochs; checkpoint written to "
                  << checkpoint << " (continue with --resume " << checkpoint << ")\n";
        std::cout.flush();
        std::exit(130);
    }
    write_output(o.output, rmdn::serialise_model(result.model));
    if (o.json && o.output != "-") {
        std::cout << nlohmann::json{{"output", o.output},
                                    {"examples", o.examples.size()},
                                    {"sequences", sequences},
                                    {"strokes", [&] {
                                         std::size_t n = 0;
                                         for (const Plan& p : plans) n += stroke_count(p);
                                         return n;
                                     }()},
                                    {"parameters", result.model.net.params().size()},
                                    {"epochs_run", result.model.training["epochs_run"]},
                                    {"best_validation_nll", result.model.training["best_validation_nll"]},
                                    {"data_digest", result.model.data_digest},
                                    {"seconds", seconds}}
                         .dump()
                  << "\n";
    }
}

void setup_train(CLI::App& root) {
    auto opts = std::make_shared<TrainOptions>();
    rmdn::TrainConfig& c = opts->config;
    CLI::App* cmd = root.add_subcommand("train", "Learn a style: 'dpp' predicts each stroke's dynamic parameters (Δt, θ) from its targets; "
                                                 "'vtp' predicts sequences of targets (new shapes, for 'ductus generate'). "
                                                 "Ctrl-C writes OUTPUT.ckpt and exits; continue with --resume. See docs/rmdn.md");
    cmd->add_option("kind", opts->kind, "What to train: dpp or vtp")->required();
    cmd->add_option("examples", opts->examples, "Example plans or drawings (any supported format)")->required();
    cmd->add_option("-o,--output", opts->output, "Model file to write")->required();
    cmd->add_option("--augment", opts->augment, "Augmented variations per example")->capture_default_str()->check(CLI::Range(0, 1000000));
    cmd->add_option("--offset", opts->offset, "vtp: augmentation offsets of the targets, share of the example's bounding-box diagonal")
        ->capture_default_str()->check(CLI::Range(0.0, 1.0));
    cmd->add_option("--chain", opts->chain, "vtp: examples per training sequence, one after another, drawn from one folder "
                                            "(one writer), so the model learns how a hand goes on after a drawing")
        ->capture_default_str()->check(CLI::Range(1, 1000));
    cmd->add_option("--layers", opts->layers, "LSTM layers")->capture_default_str()->check(CLI::Range(1, 8));
    cmd->add_option("--hidden", opts->hidden, "LSTM units per layer")->capture_default_str()->check(CLI::Range(1, 4096));
    cmd->add_option("--mixtures", opts->mixtures, "Gaussian mixture components K")->capture_default_str()->check(CLI::Range(1, 128));
    cmd->add_option("--seq", c.seq_length, "Window length L for truncated BPTT (50 % overlap)")->capture_default_str()->check(CLI::Range(2, 100000));
    cmd->add_option("--epochs", c.epochs, "Maximum epochs")->capture_default_str()->check(CLI::Range(1, 1000000));
    cmd->add_option("--batch", c.batch, "Windows per batch")->capture_default_str()->check(CLI::Range(1, 100000));
    cmd->add_option("--lr", c.learning_rate, "Adam learning rate")->capture_default_str()->check(CLI::PositiveNumber);
    cmd->add_option("--clip", c.clip_norm, "Global L2 gradient norm limit")->capture_default_str()->check(CLI::PositiveNumber);
    cmd->add_option("--keep", c.keep, "Dropout keep probability")->capture_default_str()->check(CLI::Range(0.05, 1.0));
    cmd->add_option("--validation", c.validation_fraction, "Share of sequences held out for early stopping")->capture_default_str()
        ->check(CLI::Range(0.0, 0.9));
    cmd->add_option("--patience", c.patience, "Epochs without validation improvement before stopping")->capture_default_str()
        ->check(CLI::Range(1, 1000000));
    cmd->add_option("--threads", c.threads, "Worker threads: each batch is cut into shards of 16 windows trained in parallel (same model for any N)")->capture_default_str()
        ->check(CLI::Range(1, 256));
    cmd->add_option("--seed", c.seed, "Seed for initialisation, augmentation, shuffling and dropout")->capture_default_str();
    c.initialisations = 3;
    cmd->add_option("--initialisations", c.initialisations,
                    "Initialisations tried for a tenth of the epochs (at most 20) each; the best by validation NLL is trained on "
                    "(1: the seed's own only)")
        ->capture_default_str()->check(CLI::Range(1, 100));
    cmd->add_option("--resume", opts->resume, "Continue from a checkpoint written on Ctrl-C (same examples and options)");
    cmd->add_option("--from", opts->from, "vtp: fine-tune this trained shape model on the examples (e.g. one writer's letters) "
                                          "instead of starting afresh; its architecture and normalisation are kept");
    cmd->add_flag("--no-style-code", opts->no_style_code, "vtp: no style code — priming then sets only the LSTM state (the paper's "
                                                          "priming, which does not carry a hand's shapes at small sizes; see docs/rmdn.md)");
    cmd->add_flag("--json", opts->json, "Print a JSON summary on stdout");
    cmd->add_flag("-q,--quiet", opts->quiet, "No progress bar");
    cmd->callback([opts] { run_train(*opts); });
}

const CommandRegistration registration{60, &setup_train};

}  // namespace
}  // namespace ductus::cli
