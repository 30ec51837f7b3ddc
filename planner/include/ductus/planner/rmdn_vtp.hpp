#pragma once
// The virtual-target predictor (VTP, paper §4.3, DESIGN §5): like Graves' handwriting model on the
// sparse targets of a plan. A plan's targets, across gestures, form one sequence of points; point j
// carries Δv_j = p_j − p_{j−1} in units of the plan's bounding-box diagonal (0 for the first point)
// and u_j = 1 when it starts a gesture (the pen travels up to it). Step j's input is [Δv_j, u_j],
// its target [Δv_{j+1}, u_{j+1}]: a bivariate mixture over Δv plus a Bernoulli pen-up logit.
//
// Generation samples a target sequence, splits it into gestures at the pen-ups and gives it
// dynamics with a DPP (rmdn_dpp.hpp); priming the two models with different examples mixes styles.
#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "ductus/planner/plan.hpp"
#include "ductus/planner/rmdn_dpp.hpp"
#include "ductus/planner/rmdn_model.hpp"
#include "ductus/planner/rmdn_train.hpp"

namespace ductus::rmdn {

struct VtpPoint {
    Vec2 dv;              ///< from the previous point, in bounding-box diagonals ((0, 0) for the first)
    bool pen_up = false;  ///< this point starts a gesture
};

/// The points of a plan, gestures in order.
std::vector<VtpPoint> vtp_points(const Plan& plan);
/// Mean and standard deviation of Δv (columns 0 and 1 of Normalisation; the others stay 0 / 1) and
/// the longest pen-down step (pen_down_step_max).
Normalisation fit_vtp_normalisation(std::span<const std::vector<VtpPoint>> data);
/// Inputs [Δv', u] and targets [Δv'_next, u_next] for points 0 … n−2 (target width 3). With a
/// style code (style_code), it follows [Δv', u] in every step's input.
Sequence make_vtp_sequence(std::span<const VtpPoint> points, const Normalisation& norm, std::span<const float> code = {});

/// Style code (docs/rmdn.md, "Priming by a style code"): statistics of a point sequence's pen-down
/// steps that a hand keeps from letter to letter, in the order of kStyleFeatureNames — the axis of
/// the steps' second moments as (Sxx − Syy)/(Sxx + Syy) and 2Sxy/(Sxx + Syy), the slant Sxy/Syy
/// (the shear x += s·y adds s to it), log mean |Δv|, mean |turning angle| and the pen-up rate.
/// NaN where a feature is undefined (no pen-down steps, no turns).
inline constexpr int kStyleFeatures = static_cast<int>(kStyleFeatureNames.size());
std::array<double, kStyleFeatureNames.size()> style_features(std::span<const VtpPoint> points);
/// The features z-scored with the model's style statistics and clamped to ±4; an undefined feature
/// is 0 (the training mean). Empty when the model has no style code.
std::vector<float> style_code(const Model& model, std::span<const VtpPoint> points);
/// Mean and standard deviation of the features over `samples` (undefined values skipped) into
/// norm.style_mean / style_scale.
void fit_style_normalisation(std::span<const std::vector<VtpPoint>> samples, Normalisation& norm);

/// `count` copies of `plan` whose targets are moved by independent normal offsets with standard
/// deviation `offset` × the plan's bounding-box diagonal (the VTP's augmentation, §4.3).
std::vector<Plan> augment_targets(const Plan& plan, std::size_t count, double offset, std::uint64_t seed);

/// The points of several plans as one sequence: each plan in units of its own bounding-box
/// diagonal, its box placed `gap` diagonals to the right of the previous one, and its first point
/// reached with a pen-up. Trained on such chains, the VTP learns how a hand goes on after a
/// drawing ends, which is what sampling after a prime (or past one drawing's length) asks of it.
std::vector<VtpPoint> chain_points(std::span<const Plan> plans, double gap = 0.25);
/// Each group's plans in a seeded order, cut into chains of `length` (the last may be shorter).
/// Group by writer: a chain then holds one hand only. With `code_points`, it receives for each chain
/// the number of points of its first max(1, n − 1) drawings: the prefix whose style code the
/// training conditions the whole chain on, so the code of a hand's first letters must predict the
/// next one, as a prime's code must at generation.
std::vector<std::vector<VtpPoint>> make_chains(std::span<const std::vector<Plan>> groups, std::size_t length, std::uint64_t seed,
                                               std::vector<std::size_t>* code_points = nullptr);

/// Trains a VTP (model kind "vtp", Shape::pen_head) on point sequences (vtp_points, make_chains);
/// as train_dpp otherwise. With shape.style = kStyleFeatures, every step of sequence i also gets
/// the style code of its first code_points[i] points (make_chains; all points when the span is
/// empty), and the model keeps the features' statistics.
DppTraining train_vtp_points(std::span<const std::vector<VtpPoint>> sequences, const Shape& shape, const TrainConfig& config,
                             const std::function<void(const EpochReport&)>& progress = {}, const std::atomic<bool>* stop = nullptr,
                             const Model* resume = nullptr, std::span<const std::size_t> code_points = {});
/// Fine-tunes a trained VTP on a few sequences (one writer's examples, make_chains): training starts
/// from `base` (its shape, normalisation, style statistics and weights) with a fresh optimiser.
/// Few-shot style: the shapes it then samples lean toward those examples.
DppTraining adapt_vtp(const Model& base, std::span<const std::vector<VtpPoint>> sequences, const TrainConfig& config,
                      const std::function<void(const EpochReport&)>& progress = {}, const std::atomic<bool>* stop = nullptr,
                      std::span<const std::size_t> code_points = {});
/// train_vtp_points on one sequence per plan.
DppTraining train_vtp(std::span<const Plan> plans, const Shape& shape, const TrainConfig& config,
                      const std::function<void(const EpochReport&)>& progress = {}, const std::atomic<bool>* stop = nullptr,
                      const Model* resume = nullptr);

/// Mean per-step NLL (mixture + pen-up BCE, normalised units) of the plans' targets under the model
/// (with a style code: each plan's own).
double vtp_nll(Model& model, std::span<const Plan> plans);

struct TargetSampleOptions {
    std::size_t targets = 40;       ///< points to generate (≥ 2)
    std::uint64_t seed = 1;
    double bias = 0.0;              ///< ≥ 0, on the mixture (Graves §5.4); the pen-up draw is unbiased
    std::span<const Plan> primes;   ///< run these examples, chained as in training (chain_points), first
};

/// A sampled point sequence in diagonal units: the first point is at the origin and starts a gesture.
/// After a prime the network continues from the jump it draws to the new tag's first point, as it
/// learned between the letters of a chain. A model with a style code gets the code of the chained
/// primes at every step (prime and samples); without primes the code is 0 (the training mean).
std::vector<VtpPoint> sample_points(Model& vtp, const TargetSampleOptions& options);

/// Positions of a point sequence split into gestures at the pen-ups; gestures of one point are
/// dropped (if none has two points, all points form one gesture). The result is translated to
/// start at the origin and scaled so its bounding-box diagonal is `size`; strokes get the default
/// parameters. Throws WorkError when fewer than two distinct points remain.
Plan points_to_plan(std::span<const VtpPoint> points, double size);

struct GenerateOptions {
    TargetSampleOptions targets;       ///< seed, bias and priming of the VTP
    PredictOptions dynamics;           ///< seed, bias and priming of the DPP
    double size = 100.0;               ///< bounding-box diagonal of the result (plan units, mm)
};

/// A new plan: targets from the VTP, dynamics from the DPP. Always validates.
Plan generate(Model& vtp, Model& dpp, const GenerateOptions& options);

}  // namespace ductus::rmdn
