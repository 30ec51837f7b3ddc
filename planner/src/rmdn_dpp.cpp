// DPP data preparation, training entry point and prediction (sampling, priming, clamping).
#include "ductus/planner/rmdn_dpp.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "ductus/planner/errors.hpp"
#include "rmdn_common.hpp"

namespace ductus::rmdn {
namespace {

double plan_diagonal(const Plan& plan) { return detail::plan_box(plan).diagonal(); }

std::array<double, 5> raw_input(const DppStep& s) { return {s.dv.x, s.dv.y, s.pen_up ? 1.0 : 0.0, s.prev_dt, s.prev_theta}; }

// An unknown previous Δt or θ (NaN: the sequence start, or a gesture's unused first Δt) enters as
// 0, the training mean.
void normalise_input(const std::array<double, 5>& raw, const Normalisation& n, float* out) {
    for (int c = 0; c < 5; ++c) {
        const auto k = static_cast<std::size_t>(c);
        if (c == 2)
            out[k] = static_cast<float>(raw[k]);
        else
            out[k] = std::isnan(raw[k]) ? 0.0f : static_cast<float>((raw[k] - n.mean[k]) / n.scale[k]);
    }
}

constexpr double kUnknown = std::numeric_limits<double>::quiet_NaN();

// Stroke i of gesture g as a DPP step, after a stroke with (prev_dt, prev_theta); dt, θ not set.
DppStep step_input(const Gesture& g, std::size_t i, double unit, double prev_dt, double prev_theta) {
    DppStep s;
    s.dv = (g.targets[i + 1] - g.targets[i]) / unit;
    s.pen_up = i == 0;
    s.prev_dt = prev_dt;
    s.prev_theta = prev_theta;
    return s;
}

constexpr double kThetaLimit = 0.95 * std::numbers::pi;

}  // namespace

std::vector<DppStep> dpp_steps(const Plan& plan) {
    const double unit = plan_diagonal(plan);
    std::vector<DppStep> out;
    double prev_dt = kUnknown, prev_theta = kUnknown;
    for (const Gesture& g : plan.gestures) {
        for (std::size_t i = 0; i < g.strokes.size(); ++i) {
            DppStep s = step_input(g, i, unit, prev_dt, prev_theta);
            s.dt = i == 0 ? kUnknown : g.strokes[i].dt;  // Δt of a gesture's first stroke is unused (DESIGN §3)
            s.theta = g.strokes[i].theta;
            prev_dt = s.dt;
            prev_theta = s.theta;
            out.push_back(s);
        }
    }
    return out;
}

Normalisation fit_normalisation(std::span<const std::vector<DppStep>> data) {
    Normalisation n;
    // Columns 3 and 4 take the statistics of the targets (Δt, θ): the previous stroke's values are
    // the same quantities one step later. Unknown (NaN) Δt values are skipped.
    std::array<double, 5> sum{}, sq{}, count{};
    n.dt_min = n.theta_min = std::numeric_limits<double>::infinity();
    n.dt_max = n.theta_max = -std::numeric_limits<double>::infinity();
    auto add = [&](std::size_t c, double v) {
        if (std::isnan(v)) return;
        sum[c] += v;
        sq[c] += v * v;
        ++count[c];
    };
    std::size_t steps = 0;
    for (const auto& seq : data)
        for (const DppStep& s : seq) {
            add(0, s.dv.x);
            add(1, s.dv.y);
            add(3, s.dt);
            add(4, s.theta);
            ++steps;
            if (!std::isnan(s.dt)) {
                n.dt_min = std::min(n.dt_min, s.dt);
                n.dt_max = std::max(n.dt_max, s.dt);
            }
            n.theta_min = std::min(n.theta_min, s.theta);
            n.theta_max = std::max(n.theta_max, s.theta);
        }
    if (steps == 0) throw InputError("no strokes to learn from");
    if (count[3] == 0) {  // only single-stroke gestures: no Δt is ever used
        n.dt_min = n.dt_max = 0.5;
        count[3] = 1;
        sum[3] = 0.5;
        sq[3] = 0.25;
    }
    for (std::size_t c = 0; c < 5; ++c) {
        if (c == 2) continue;
        n.mean[c] = sum[c] / count[c];
        const double var = std::max(0.0, sq[c] / count[c] - n.mean[c] * n.mean[c]);
        n.scale[c] = std::sqrt(var) > 1e-9 ? std::sqrt(var) : 1.0;
    }
    n.theta_min = std::max(n.theta_min, -kThetaLimit);
    n.theta_max = std::min(n.theta_max, kThetaLimit);
    return n;
}

Sequence make_sequence(std::span<const DppStep> steps, const Normalisation& n) {
    Sequence s;
    s.inputs.resize(steps.size() * 5);
    s.targets.resize(steps.size() * 2);
    for (std::size_t i = 0; i < steps.size(); ++i) {
        normalise_input(raw_input(steps[i]), n, s.inputs.data() + 5 * i);
        // NaN (unknown Δt) stays NaN: the loss then takes θ's marginal (mixture_nll).
        s.targets[2 * i] = static_cast<float>((steps[i].dt - n.mean[3]) / n.scale[3]);
        s.targets[2 * i + 1] = static_cast<float>((steps[i].theta - n.mean[4]) / n.scale[4]);
    }
    return s;
}

std::string data_digest(std::span<const std::vector<DppStep>> data) {
    std::uint64_t h = fnv1a64({});
    for (const auto& seq : data) {
        for (const DppStep& s : seq) {
            const double v[7] = {s.dv.x, s.dv.y, s.pen_up ? 1.0 : 0.0, s.prev_dt, s.prev_theta, s.dt, s.theta};
            h = fnv1a64(std::string_view(reinterpret_cast<const char*>(v), sizeof v), h);
        }
        h = fnv1a64("|", h);
    }
    return detail::digest_text(h);
}

DppTraining train_dpp(std::span<const Plan> plans, const Shape& shape_in, const TrainConfig& config,
                      const std::function<void(const EpochReport&)>& progress, const std::atomic<bool>* stop, const Model* resume) {
    std::vector<std::vector<DppStep>> data;
    for (const Plan& p : plans) {
        auto steps = dpp_steps(p);
        if (!steps.empty()) data.push_back(std::move(steps));
    }
    if (data.empty()) throw InputError("no strokes to learn from");
    Shape shape = shape_in;
    shape.inputs = 5;
    shape.pen_head = false;
    const auto make = [&](const Normalisation& n) {
        std::vector<Sequence> seqs;
        for (const auto& d : data) seqs.push_back(make_sequence(d, n));
        return seqs;
    };
    return detail::train_model("dpp", shape, resume != nullptr ? resume->norm : fit_normalisation(data), data_digest(data), make, data.size(),
                               config, progress, stop, resume);
}

double dpp_nll(Model& model, std::span<const Plan> plans) {
    std::vector<Sequence> seqs;
    for (const Plan& p : plans) {
        const auto steps = dpp_steps(p);
        if (!steps.empty()) seqs.push_back(make_sequence(steps, model.norm));
    }
    return evaluate_nll(model.net, seqs);
}

Plan predict_dynamics(Model& model, const Plan& plan, const PredictOptions& o) {
    detail::Runner run(model, "dpp", "DPP", o.seed, o.bias);
    const Normalisation& n = model.norm;
    float x[5];
    double prev_dt = kUnknown, prev_theta = kUnknown;
    if (o.prime != nullptr) {
        for (const DppStep& s : dpp_steps(*o.prime)) {
            normalise_input(raw_input(s), n, x);
            run.step(x);
            prev_dt = s.dt;
            prev_theta = s.theta;
        }
    }
    const double th_lo = std::max(n.theta_min, -kThetaLimit), th_hi = std::min(n.theta_max, kThetaLimit);
    Plan out = plan;
    const double unit = plan_diagonal(plan);
    for (Gesture& g : out.gestures) {
        for (std::size_t i = 0; i < g.strokes.size(); ++i) {
            normalise_input(raw_input(step_input(g, i, unit, prev_dt, prev_theta)), n, x);
            run.step(x);
            const auto [z1, z2] = run.draw(o.most_likely);
            const double dt = detail::denormalise(z1, n, 3, n.dt_min, n.dt_max, 0.5 * (n.dt_min + n.dt_max));
            const double th = detail::denormalise(z2, n, 4, th_lo, th_hi, 0.0);
            // A gesture's first Δt is unused and was never learnt: keep the plan's own value.
            if (i > 0) g.strokes[i].dt = dt;
            g.strokes[i].theta = th;
            prev_dt = i > 0 ? dt : kUnknown;
            prev_theta = th;
        }
    }
    validate(out);
    return out;
}

Plan stylise(Model& model, const Trace& drawing, const PredictOptions& options, const ReconstructOptions& reconstruction) {
    return predict_dynamics(model, reconstruct(drawing, reconstruction).plan, options);
}

}  // namespace ductus::rmdn
