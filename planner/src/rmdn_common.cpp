// Shared DPP/VTP scaffolding (rmdn_common.hpp).
#include "rmdn_common.hpp"

#include <cstdio>
#include <limits>
#include <optional>
#include <utility>

#include "ductus/planner/errors.hpp"

namespace ductus::rmdn::detail {

Box plan_box(const Plan& plan) {
    Box b;
    for (const Gesture& g : plan.gestures)
        for (const Vec2& v : g.targets) b.add(v);
    return b;
}

std::string digest_text(std::uint64_t hash) {
    char b[40];
    std::snprintf(b, sizeof b, "fnv1a64:%016llx", static_cast<unsigned long long>(hash));
    return b;
}

DppTraining train_model(const std::string& kind, Shape shape, const Normalisation& fitted, const std::string& digest,
                        const std::function<std::vector<Sequence>(const Normalisation&)>& make, std::size_t sequence_count,
                        const TrainConfig& config, const std::function<void(const EpochReport&)>& progress,
                        const std::atomic<bool>* stop, const Model* resume, const Model* init) {
    DppTraining out;
    Model& m = out.model;
    m.kind = kind;
    if (resume != nullptr) {
        if (!resume->checkpoint) throw InputError("the model given to resume is not a checkpoint");
        if (resume->kind != kind)
            throw InputError("the checkpoint given to resume is a '" + resume->kind + "' model, not a " +
                             (kind == "vtp" ? std::string("VTP") : std::string("DPP")));
        if (resume->data_digest != digest)
            throw InputError("the checkpoint was trained on different data (digest " + resume->data_digest + ", these examples give " +
                             digest + ")");
        m.shape = resume->shape;
        m.norm = resume->norm;
        m.net = resume->net;
    } else if (init != nullptr) {
        if (init->kind != kind) throw InputError("the model to start from is a '" + init->kind + "' model, not a " + (kind == "vtp" ? std::string("VTP") : std::string("DPP")));
        m.shape = init->shape;
        m.norm = init->norm;
        m.net = init->net;
    } else {
        m.shape = shape;
        m.norm = fitted;
        m.net = Network<float>(m.shape);
        m.net.initialise(config.seed);
    }
    m.data_digest = digest;
    // A fresh run: each initialisation trained for a few epochs on the same split and batch order;
    // the best by validation NLL goes on from where its trial stopped (its optimiser state too).
    const int trials = resume == nullptr && init == nullptr ? std::max(1, config.initialisations) : 1;
    const int trial_epochs = config.trial_epochs();
    const bool trying = trials > 1 && config.epochs > trial_epochs;
    auto report = [&](int trial) {
        return [&, trial](const EpochReport& r) {
            if (!progress) return;
            EpochReport t = r;
            t.epochs = config.epochs;
            t.trial = trial;
            t.trials = trying ? trials : 0;
            t.trial_epochs = trying ? trial_epochs : 0;
            progress(t);
        };
    };
    std::optional<TrainerState> state = resume != nullptr ? std::optional<TrainerState>(*resume->checkpoint) : std::nullopt;
    int chosen = 0;
    nlohmann::json trial_validation = nlohmann::json::array();  // each tried initialisation's best validation NLL
    bool interrupted = false;
    const std::vector<Sequence> sequences = make(m.norm);  // each trainer takes its own copy
    if (trying) {
        TrainConfig trial_config = config;
        trial_config.epochs = trial_epochs;
        double best = std::numeric_limits<double>::infinity();
        for (int c = 0; c < trials && !interrupted; ++c) {
            Network<float> net(m.shape);
            net.initialise(c == 0 ? config.seed : config.seed + 0x9e3779b97f4a7c15ULL * static_cast<std::uint64_t>(c));
            Trainer trial(net, sequences, trial_config);
            interrupted = !trial.run(report(c + 1), stop);
            const double v = trial.best_validation();
            // Interrupted, the checkpoint continues the initialisation being tried.
            if (interrupted || v < best) {
                best = v;
                state = trial.state();
                chosen = c;
                m.net = std::move(net);
            }
            if (!interrupted) trial_validation.push_back(std::isfinite(v) ? nlohmann::json(v) : nlohmann::json());
        }
    }
    Trainer trainer(m.net, sequences, config);
    if (state) trainer.restore(std::move(*state));
    out.training_sequences = trainer.training_sequences();
    out.validation_sequences = trainer.validation_sequences();
    out.finished = !interrupted && trainer.run(report(0), stop);
    m.training = {{"seq_length", config.seq_length}, {"batch", config.batch}, {"epochs", config.epochs},
                  {"epochs_run", trainer.state().epoch}, {"learning_rate", config.learning_rate},
                  {"clip_norm", config.clip_norm}, {"keep", config.keep}, {"validation_fraction", config.validation_fraction},
                  {"patience", config.patience}, {"seed", config.seed}, {"sequences", sequence_count},
                  {"training_sequences", out.training_sequences}, {"validation_sequences", out.validation_sequences},
                  {"best_validation_nll", std::isfinite(trainer.best_validation()) ? nlohmann::json(trainer.best_validation()) : nlohmann::json()},
                  {"initialisations", trying ? trials : 1}, {"trial_epochs", trying ? trial_epochs : 0}, {"initialisation", chosen}};
    if (trying) m.training["trial_validation_nll"] = trial_validation;
    if (!out.finished) m.checkpoint = trainer.state();
    return out;
}

Runner::Runner(Model& model, std::string_view kind, std::string_view what, std::uint64_t seed, double bias)
    : model_(model), sampler_(seed, bias) {
    if (model.kind != kind || model.shape.pen_head != (kind == "vtp"))
        throw InputError("the model is a '" + model.kind + "' model, not a " + std::string(what));
    state_ = model.net.initial_state();
    y_.resize(static_cast<std::size_t>(model.shape.outputs()));
}

std::pair<double, double> Runner::draw(bool most_likely) {
    const int K = model_.shape.mixtures;
    const std::span<const float> mixture(y_.data(), static_cast<std::size_t>(6 * K));
    return most_likely ? MixtureSampler::most_likely(mixture, K) : sampler_.sample(mixture, K);
}

}  // namespace ductus::rmdn::detail
