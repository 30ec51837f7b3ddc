// Shared DPP/VTP scaffolding (rmdn_common.hpp).
#include "rmdn_common.hpp"

#include <cstdio>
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
    Trainer trainer(m.net, make(m.norm), config);
    if (resume != nullptr) trainer.restore(*resume->checkpoint);
    out.training_sequences = trainer.training_sequences();
    out.validation_sequences = trainer.validation_sequences();
    out.finished = trainer.run(progress, stop);
    m.training = {{"seq_length", config.seq_length}, {"batch", config.batch}, {"epochs", config.epochs},
                  {"epochs_run", trainer.state().epoch}, {"learning_rate", config.learning_rate},
                  {"clip_norm", config.clip_norm}, {"keep", config.keep}, {"validation_fraction", config.validation_fraction},
                  {"patience", config.patience}, {"seed", config.seed}, {"sequences", sequence_count},
                  {"training_sequences", out.training_sequences}, {"validation_sequences", out.validation_sequences},
                  {"best_validation_nll", std::isfinite(trainer.best_validation()) ? nlohmann::json(trainer.best_validation()) : nlohmann::json()}};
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
