#pragma once
// What the DPP (rmdn_dpp.cpp) and the VTP (rmdn_vtp.cpp) share: the plan's unit of length, the
// data digest's text form, the training entry point around Trainer, and the step-by-step runner
// used for priming and sampling.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "ductus/planner/plan.hpp"
#include "ductus/planner/rmdn_dpp.hpp"
#include "ductus/planner/rmdn_model.hpp"
#include "ductus/planner/rmdn_sample.hpp"
#include "ductus/planner/rmdn_train.hpp"

namespace ductus::rmdn::detail {

struct Box {
    Vec2 lo{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
    Vec2 hi{-std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
    void add(Vec2 v) {
        lo = {std::min(lo.x, v.x), std::min(lo.y, v.y)};
        hi = {std::max(hi.x, v.x), std::max(hi.y, v.y)};
    }
    /// The unit of Δv: the diagonal, or 1 for an empty or degenerate box.
    [[nodiscard]] double diagonal() const {
        const double d = norm(hi - lo);
        return d > 0.0 && std::isfinite(d) ? d : 1.0;
    }
};

Box plan_box(const Plan& plan);

/// "fnv1a64:<16 hex digits>".
std::string digest_text(std::uint64_t hash);

/// Everything train_dpp and train_vtp do once their data is ready: resume checks (checkpoint,
/// digest), initialisation, the Trainer run and the model's training record. `sequences` are
/// built by `make(norm)` with the normalisation of the new model or of the checkpoint. With `init`
/// (a trained model of the same kind), training starts from its weights, shape and normalisation
/// with a fresh optimiser: fine-tuning on new data.
DppTraining train_model(const std::string& kind, Shape shape, const Normalisation& fitted, const std::string& digest,
                        const std::function<std::vector<Sequence>(const Normalisation&)>& make, std::size_t sequence_count,
                        const TrainConfig& config, const std::function<void(const EpochReport&)>& progress,
                        const std::atomic<bool>* stop, const Model* resume, const Model* init = nullptr);

/// Step-by-step use of a model (priming, sampling): the network's state, the head's outputs and a
/// seeded sampler. Checks the model's kind first.
class Runner {
public:
    Runner(Model& model, std::string_view kind, std::string_view what, std::uint64_t seed, double bias);
    /// One step on normalised inputs; the head's outputs are then in outputs().
    void step(std::span<const float> x) { model_.net.step(state_, x, y_); }
    /// (z1, z2) in normalised units: a draw from the mixture, or its most probable component's mean.
    std::pair<double, double> draw(bool most_likely = false);
    /// A Bernoulli draw on the pen-up logit (VTP).
    bool pen_up() { return sampler_.bernoulli(static_cast<double>(y_[static_cast<std::size_t>(6 * model_.shape.mixtures)])); }
    [[nodiscard]] const Normalisation& norm() const { return model_.norm; }

private:
    Model& model_;
    State<float> state_;
    std::vector<float> y_;
    MixtureSampler sampler_;
};

/// z in normalised units back to data units with column c's statistics, clamped to [lo, hi];
/// `fallback` when it is not finite.
inline double denormalise(double z, const Normalisation& n, std::size_t c, double lo, double hi, double fallback) {
    const double v = z * n.scale[c] + n.mean[c];
    return std::isfinite(v) ? std::clamp(v, lo, hi) : fallback;
}

}  // namespace ductus::rmdn::detail
