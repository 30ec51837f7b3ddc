#pragma once
// The dynamic-parameter predictor (DPP, paper §3.4/§4.1–4.2): from a plan's targets, predict each
// stroke's dynamic parameters (Δt, θ) in a learnt style.
//
// Per stroke i the input is x_i = [Δv_i (2), u_i, Δt_{i−1}, θ_{i−1}] with Δv in units of the plan's
// bounding-box diagonal (so a style does not depend on the drawing's size) and u_i = 1 on the first
// stroke of each gesture (it follows a pen-up); the target is (Δt_i, θ_i). One plan is one sequence.
#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <vector>

#include "ductus/planner/plan.hpp"
#include "ductus/planner/reconstruct.hpp"
#include "ductus/planner/trace.hpp"
#include "ductus/planner/rmdn_model.hpp"
#include "ductus/planner/rmdn_train.hpp"

namespace ductus::rmdn {

/// NaN marks an unknown value: Δt of a gesture's first stroke (the ΣΛ model never uses it, so it
/// is not learnt: the loss takes θ's marginal there), and the previous Δt, θ at the start of a
/// sequence or after a gesture's first stroke (they enter the network as 0, the training mean).
struct DppStep {
    Vec2 dv;  ///< in bounding-box diagonals
    bool pen_up = false;
    double prev_dt = 0.0, prev_theta = 0.0;
    double dt = 0.0, theta = 0.0;
};

/// The DPP steps of a plan, gestures in order (state carries across gestures; u marks the lifts).
std::vector<DppStep> dpp_steps(const Plan& plan);
/// Mean and standard deviation per input column (u untouched) and the target ranges.
Normalisation fit_normalisation(std::span<const std::vector<DppStep>> data);
Sequence make_sequence(std::span<const DppStep> steps, const Normalisation& norm);
/// "fnv1a64:…" over the exact values of the training steps.
std::string data_digest(std::span<const std::vector<DppStep>> data);

struct DppTraining {
    Model model;
    bool finished = true;  ///< false when interrupted (the model then carries a checkpoint)
    std::size_t training_sequences = 0, validation_sequences = 0;
};

/// Trains a DPP on `plans` (augment them first). With `resume`, continues that checkpoint (its
/// shape and normalisation win). The returned model holds the best weights by validation NLL, or
/// on interruption the weights and optimiser state of the last completed epoch.
DppTraining train_dpp(std::span<const Plan> plans, const Shape& shape, const TrainConfig& config,
                      const std::function<void(const EpochReport&)>& progress = {}, const std::atomic<bool>* stop = nullptr,
                      const Model* resume = nullptr);

/// Mean per-step NLL (normalised units) of the plans' own dynamic parameters under the model.
double dpp_nll(Model& model, std::span<const Plan> plans);

struct PredictOptions {
    std::uint64_t seed = 1;
    double bias = 0.0;           ///< ≥ 0; larger is tidier (Graves §5.4)
    const Plan* prime = nullptr; ///< run this example with its true parameters first
    bool most_likely = false;    ///< take the most probable component's mean instead of sampling
};

/// `plan` with every stroke's Δt and θ replaced by the model's predictions (T, Ac and the targets
/// unchanged). Predictions are clamped to |θ| ≤ 0.95π and the training data's Δt and θ ranges,
/// so the result always validates.
Plan predict_dynamics(Model& model, const Plan& plan, const PredictOptions& options = {});

/// Stylisation (paper §4.2): reconstruct the drawing, discard its dynamic parameters and predict
/// new ones with the model (optionally primed).
Plan stylise(Model& model, const Trace& drawing, const PredictOptions& options = {}, const ReconstructOptions& reconstruction = {});
/// The same for a plan: its targets are kept, its Δt and θ replaced.
inline Plan stylise(Model& model, const Plan& plan, const PredictOptions& options = {}) { return predict_dynamics(model, plan, options); }

}  // namespace ductus::rmdn
