// VTP data preparation, augmentation, training entry point, sampling and generation.
#include "ductus/planner/rmdn_vtp.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "ductus/planner/errors.hpp"
#include "rmdn_common.hpp"
#include "rmdn_random.hpp"

namespace ductus::rmdn {
namespace {

using detail::Box;
using detail::plan_box;

void vtp_input(const VtpPoint& p, const Normalisation& n, float* out) {
    out[0] = static_cast<float>((p.dv.x - n.mean[0]) / n.scale[0]);
    out[1] = static_cast<float>((p.dv.y - n.mean[1]) / n.scale[1]);
    out[2] = p.pen_up ? 1.0f : 0.0f;
}

std::string vtp_digest(std::span<const std::vector<VtpPoint>> data) {
    std::uint64_t h = fnv1a64("vtp");
    for (const auto& seq : data) {
        for (const VtpPoint& p : seq) {
            const double v[3] = {p.dv.x, p.dv.y, p.pen_up ? 1.0 : 0.0};
            h = fnv1a64(std::string_view(reinterpret_cast<const char*>(v), sizeof v), h);
        }
        h = fnv1a64("|", h);
    }
    return detail::digest_text(h);
}

constexpr double kMaxStep = 2.0;  // a sampled Δv is clamped to ±2 diagonals per axis

}  // namespace

std::vector<VtpPoint> vtp_points(const Plan& plan) {
    const double unit = plan_box(plan).diagonal();
    std::vector<VtpPoint> out;
    bool first = true;
    Vec2 prev{};
    for (const Gesture& g : plan.gestures)
        for (std::size_t i = 0; i < g.targets.size(); ++i) {
            out.push_back({first ? Vec2{} : (g.targets[i] - prev) / unit, i == 0});
            prev = g.targets[i];
            first = false;
        }
    return out;
}

Normalisation fit_vtp_normalisation(std::span<const std::vector<VtpPoint>> data) {
    Normalisation n;
    double sum[2]{}, sq[2]{}, count = 0;
    for (const auto& seq : data)
        for (const VtpPoint& p : seq) {
            const double v[2] = {p.dv.x, p.dv.y};
            for (int c = 0; c < 2; ++c) {
                sum[c] += v[c];
                sq[c] += v[c] * v[c];
            }
            ++count;
        }
    if (count == 0) throw InputError("no targets to learn from");
    for (std::size_t c = 0; c < 2; ++c) {
        n.mean[c] = sum[c] / count;
        const double sd = std::sqrt(std::max(0.0, sq[c] / count - n.mean[c] * n.mean[c]));
        n.scale[c] = sd > 1e-9 ? sd : 1.0;
    }
    return n;
}

Sequence make_vtp_sequence(std::span<const VtpPoint> points, const Normalisation& n) {
    Sequence s;
    s.target_width = 3;
    if (points.size() < 2) return s;
    const std::size_t steps = points.size() - 1;
    s.inputs.resize(3 * steps);
    s.targets.resize(3 * steps);
    for (std::size_t j = 0; j < steps; ++j) {
        vtp_input(points[j], n, s.inputs.data() + 3 * j);
        vtp_input(points[j + 1], n, s.targets.data() + 3 * j);
    }
    return s;
}

std::vector<Plan> augment_targets(const Plan& plan, std::size_t count, double offset, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    NormalSampler normal;
    const double sd = offset * plan_box(plan).diagonal();
    std::vector<Plan> out(count, plan);
    for (Plan& p : out)
        for (Gesture& g : p.gestures)
            for (Vec2& v : g.targets) {
                const double ox = normal(rng) * sd;
                const double oy = normal(rng) * sd;
                v = v + Vec2{ox, oy};
            }
    return out;
}

std::vector<VtpPoint> chain_points(std::span<const Plan> plans, double gap) {
    std::vector<VtpPoint> out;
    double x0 = 0.0;  // left edge of the current plan, in the chain's running coordinates
    Vec2 last{};
    for (const Plan& p : plans) {
        const std::vector<VtpPoint> pts = vtp_points(p);
        if (pts.empty()) continue;
        const Box box = plan_box(p);
        const double unit = box.diagonal();
        // Absolute positions of this plan's points with its box's lower-left corner at (x0, 0).
        Vec2 pos = (p.gestures.front().targets.front() - box.lo) / unit + Vec2{x0, 0.0};
        for (std::size_t j = 0; j < pts.size(); ++j) {
            if (j > 0) pos = pos + pts[j].dv;
            out.push_back({out.empty() ? Vec2{} : pos - last, pts[j].pen_up});
            last = pos;
        }
        x0 += (box.hi.x - box.lo.x) / unit + gap;
    }
    return out;
}

std::vector<std::vector<VtpPoint>> make_chains(std::span<const std::vector<Plan>> groups, std::size_t length, std::uint64_t seed) {
    if (length < 1) throw InputError("chains need at least one example each");
    std::mt19937_64 rng(seed);
    std::vector<std::vector<VtpPoint>> out;
    for (const auto& group : groups) {
        std::vector<std::size_t> order(group.size());
        for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
        for (std::size_t i = order.size(); i > 1; --i)  // Fisher–Yates with our own index draw
            std::swap(order[i - 1], order[std::min(static_cast<std::size_t>(uniform01(rng) * static_cast<double>(i)), i - 1)]);
        for (std::size_t i = 0; i < order.size(); i += length) {
            std::vector<Plan> chain;
            for (std::size_t k = i; k < std::min(order.size(), i + length); ++k) chain.push_back(group[order[k]]);
            auto pts = chain_points(chain);
            if (pts.size() >= 2) out.push_back(std::move(pts));
        }
    }
    return out;
}

namespace {

// Training and fine-tuning differ only in where shape, normalisation and weights come from:
// `init` (fine-tuning), `resume` (a checkpoint), or fresh.
DppTraining train_vtp_sequences(std::span<const std::vector<VtpPoint>> sequences, Shape shape, const TrainConfig& config,
                                const std::function<void(const EpochReport&)>& progress, const std::atomic<bool>* stop,
                                const Model* resume, const Model* init) {
    std::vector<std::vector<VtpPoint>> data;
    for (const auto& pts : sequences)
        if (pts.size() >= 2) data.push_back(pts);
    if (data.empty()) throw InputError("no target sequences to learn from (each example needs two targets)");
    shape.inputs = 3;
    shape.pen_head = true;
    const auto make = [&](const Normalisation& n) {
        std::vector<Sequence> seqs;
        for (const auto& d : data) seqs.push_back(make_vtp_sequence(d, n));
        return seqs;
    };
    const Normalisation norm = init != nullptr ? init->norm : resume != nullptr ? resume->norm : fit_vtp_normalisation(data);
    return detail::train_model("vtp", init != nullptr ? init->shape : shape, norm, vtp_digest(data), make, data.size(), config, progress,
                               stop, resume, init);
}

}  // namespace

DppTraining train_vtp_points(std::span<const std::vector<VtpPoint>> sequences, const Shape& shape, const TrainConfig& config,
                             const std::function<void(const EpochReport&)>& progress, const std::atomic<bool>* stop, const Model* resume) {
    return train_vtp_sequences(sequences, shape, config, progress, stop, resume, nullptr);
}

DppTraining adapt_vtp(const Model& base, std::span<const std::vector<VtpPoint>> sequences, const TrainConfig& config,
                      const std::function<void(const EpochReport&)>& progress, const std::atomic<bool>* stop) {
    return train_vtp_sequences(sequences, base.shape, config, progress, stop, nullptr, &base);
}

DppTraining train_vtp(std::span<const Plan> plans, const Shape& shape, const TrainConfig& config,
                      const std::function<void(const EpochReport&)>& progress, const std::atomic<bool>* stop, const Model* resume) {
    std::vector<std::vector<VtpPoint>> data;
    for (const Plan& p : plans) data.push_back(vtp_points(p));
    return train_vtp_points(data, shape, config, progress, stop, resume);
}

double vtp_nll(Model& model, std::span<const Plan> plans) {
    std::vector<Sequence> seqs;
    for (const Plan& p : plans) {
        const auto pts = vtp_points(p);
        if (pts.size() >= 2) seqs.push_back(make_vtp_sequence(pts, model.norm));
    }
    return evaluate_nll(model.net, seqs);
}

std::vector<VtpPoint> sample_points(Model& model, const TargetSampleOptions& o) {
    detail::Runner run(model, "vtp", "VTP", o.seed, o.bias);
    if (o.targets < 2) throw InputError("generate: at least 2 targets are needed");
    const Normalisation& n = model.norm;
    float x[3];
    std::vector<VtpPoint> out;
    out.reserve(o.targets);
    if (!o.primes.empty()) {
        for (const VtpPoint& p : chain_points(o.primes)) {
            vtp_input(p, n, x);
            run.step(x);
        }
    } else {
        out.push_back({Vec2{}, true});
        vtp_input(out.back(), n, x);
        run.step(x);
    }
    while (out.size() < o.targets) {
        const auto [z1, z2] = run.draw();
        VtpPoint p;
        p.dv = {detail::denormalise(z1, n, 0, -kMaxStep, kMaxStep, 0.0), detail::denormalise(z2, n, 1, -kMaxStep, kMaxStep, 0.0)};
        p.pen_up = run.pen_up();
        if (out.empty()) {
            // After a prime: the drawn jump leads to the new tag, which starts a gesture at the
            // origin; the network goes on from the jump (as after a letter of a training chain).
            p.pen_up = true;
            out.push_back({Vec2{}, true});
        } else {
            out.push_back(p);
        }
        vtp_input(p, n, x);
        run.step(x);
    }
    return out;
}

Plan points_to_plan(std::span<const VtpPoint> points, double size) {
    if (!(size > 0.0) || !std::isfinite(size)) throw InputError("generate: the size must be a positive number");
    std::vector<std::vector<Vec2>> gestures;
    std::vector<Vec2> all;
    Vec2 pos{};
    for (std::size_t j = 0; j < points.size(); ++j) {
        pos = pos + points[j].dv;
        if (j == 0 || points[j].pen_up) gestures.emplace_back();
        // A repeated point adds no stroke; it would only make a zero-length one.
        if (gestures.back().empty() || norm(gestures.back().back() - pos) > 1e-9) gestures.back().push_back(pos);
        all.push_back(pos);
    }
    std::erase_if(gestures, [](const std::vector<Vec2>& g) { return g.size() < 2; });
    if (gestures.empty()) {
        std::vector<Vec2> one;
        for (const Vec2& v : all)
            if (one.empty() || norm(one.back() - v) > 1e-9) one.push_back(v);
        if (one.size() < 2) throw WorkError("generate: the sampled targets do not move (fewer than two distinct points)");
        gestures.push_back(std::move(one));
    }
    Box box;
    for (const auto& g : gestures)
        for (const Vec2& v : g) box.add(v);
    const double k = size / box.diagonal();
    Plan plan;
    for (auto& g : gestures) {
        for (Vec2& v : g) v = (v - box.lo) * k;
        plan.gestures.push_back(make_gesture(std::move(g)));
    }
    validate(plan);
    return plan;
}

Plan generate(Model& vtp, Model& dpp, const GenerateOptions& o) {
    if (dpp.kind != "dpp") throw InputError("generate: the dynamics model is a '" + dpp.kind + "' model, not a DPP");
    const std::vector<VtpPoint> points = sample_points(vtp, o.targets);
    return predict_dynamics(dpp, points_to_plan(points, o.size), o.dynamics);
}

}  // namespace ductus::rmdn
