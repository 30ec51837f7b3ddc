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
        for (std::size_t j = 0; j < seq.size(); ++j) {
            const VtpPoint& p = seq[j];
            if (j > 0 && !p.pen_up) n.pen_down_step_max = std::max(n.pen_down_step_max, norm(p.dv));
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

Sequence make_vtp_sequence(std::span<const VtpPoint> points, const Normalisation& n, std::span<const float> code) {
    Sequence s;
    s.target_width = 3;
    if (points.size() < 2) return s;
    const std::size_t steps = points.size() - 1;
    const std::size_t width = 3 + code.size();
    s.inputs.resize(width * steps);
    s.targets.resize(3 * steps);
    for (std::size_t j = 0; j < steps; ++j) {
        vtp_input(points[j], n, s.inputs.data() + width * j);
        std::copy(code.begin(), code.end(), s.inputs.begin() + static_cast<std::ptrdiff_t>(width * j + 3));
        vtp_input(points[j + 1], n, s.targets.data() + 3 * j);
    }
    return s;
}

std::array<double, kStyleFeatureNames.size()> style_features(std::span<const VtpPoint> points) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    double sxx = 0, sxy = 0, syy = 0, length = 0, turn = 0;
    std::size_t steps = 0, turns = 0, pen_ups = 0;
    for (std::size_t j = 1; j < points.size(); ++j) {  // point 0 always starts a gesture
        if (points[j].pen_up) {
            ++pen_ups;
            continue;
        }
        const Vec2 d = points[j].dv;
        sxx += d.x * d.x;
        sxy += d.x * d.y;
        syy += d.y * d.y;
        length += norm(d);
        ++steps;
        const Vec2 a = points[j - 1].dv;
        if (j >= 2 && !points[j - 1].pen_up && norm(a) > 1e-9 && norm(d) > 1e-9) {
            turn += std::abs(std::atan2(a.x * d.y - a.y * d.x, a.x * d.x + a.y * d.y));
            ++turns;
        }
    }
    std::array<double, kStyleFeatureNames.size()> f{};
    f.fill(nan);
    if (sxx + syy > 1e-18) {
        f[0] = (sxx - syy) / (sxx + syy);
        f[1] = 2.0 * sxy / (sxx + syy);
    }
    if (syy > 1e-18) f[2] = std::clamp(sxy / syy, -3.0, 3.0);
    if (steps > 0 && length > 0.0) f[3] = std::log(length / static_cast<double>(steps));
    if (turns > 0) f[4] = turn / static_cast<double>(turns);
    if (points.size() > 1) f[5] = static_cast<double>(pen_ups) / static_cast<double>(points.size() - 1);
    return f;
}

std::vector<float> style_code(const Model& model, std::span<const VtpPoint> points) {
    const auto k = static_cast<std::size_t>(model.shape.style);
    if (k == 0) return {};
    if (model.norm.style_mean.size() != k || model.norm.style_scale.size() != k)
        throw InputError("the VTP has " + std::to_string(k) + " style inputs but no statistics for them");
    const auto f = style_features(points);
    std::vector<float> code(k, 0.0f);
    for (std::size_t c = 0; c < k; ++c)
        if (std::isfinite(f[c])) code[c] = static_cast<float>(std::clamp((f[c] - model.norm.style_mean[c]) / model.norm.style_scale[c], -4.0, 4.0));
    return code;
}

void fit_style_normalisation(std::span<const std::vector<VtpPoint>> samples, Normalisation& n) {
    constexpr std::size_t k = kStyleFeatureNames.size();
    std::array<double, k> sum{}, sq{}, count{};
    for (const auto& s : samples) {
        const auto f = style_features(s);
        for (std::size_t c = 0; c < k; ++c)
            if (std::isfinite(f[c])) {
                sum[c] += f[c];
                sq[c] += f[c] * f[c];
                ++count[c];
            }
    }
    n.style_mean.assign(k, 0.0);
    n.style_scale.assign(k, 1.0);
    for (std::size_t c = 0; c < k; ++c) {
        if (count[c] == 0) continue;
        n.style_mean[c] = sum[c] / count[c];
        const double sd = std::sqrt(std::max(0.0, sq[c] / count[c] - n.style_mean[c] * n.style_mean[c]));
        n.style_scale[c] = sd > 1e-9 ? sd : 1.0;
    }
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

std::vector<std::vector<VtpPoint>> make_chains(std::span<const std::vector<Plan>> groups, std::size_t length, std::uint64_t seed,
                                               std::vector<std::size_t>* code_points) {
    if (code_points != nullptr) code_points->clear();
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
            if (pts.size() < 2) continue;
            if (code_points != nullptr) {
                const std::size_t prefix = std::max<std::size_t>(1, chain.size() - 1);
                code_points->push_back(chain.size() > 1 ? chain_points(std::span<const Plan>(chain).first(prefix)).size() : pts.size());
            }
            out.push_back(std::move(pts));
        }
    }
    return out;
}

namespace {

// Training and fine-tuning differ only in where shape, normalisation and weights come from:
// `init` (fine-tuning), `resume` (a checkpoint), or fresh.
DppTraining train_vtp_sequences(std::span<const std::vector<VtpPoint>> sequences, Shape shape, const TrainConfig& config,
                                const std::function<void(const EpochReport&)>& progress, const std::atomic<bool>* stop,
                                const Model* resume, const Model* init, std::span<const std::size_t> code_points) {
    if (!code_points.empty() && code_points.size() != sequences.size())
        throw InputError("style code prefixes: " + std::to_string(code_points.size()) + " given for " + std::to_string(sequences.size()) + " sequences");
    std::vector<std::vector<VtpPoint>> data, prefixes;
    for (std::size_t i = 0; i < sequences.size(); ++i) {
        const auto& pts = sequences[i];
        if (pts.size() < 2) continue;
        data.push_back(pts);
        const std::size_t n = code_points.empty() ? pts.size() : std::clamp<std::size_t>(code_points[i], 1, pts.size());
        prefixes.emplace_back(pts.begin(), pts.begin() + static_cast<std::ptrdiff_t>(n));
    }
    if (data.empty()) throw InputError("no target sequences to learn from (each example needs two targets)");
    if (init != nullptr) shape = init->shape;
    if (resume != nullptr) shape = resume->shape;
    if (shape.style != 0 && shape.style != kStyleFeatures)
        throw InputError("a VTP style code has " + std::to_string(kStyleFeatures) + " inputs, not " + std::to_string(shape.style));
    shape.inputs = 3 + shape.style;
    shape.pen_head = true;
    Normalisation norm = init != nullptr ? init->norm : resume != nullptr ? resume->norm : fit_vtp_normalisation(data);
    if (init == nullptr && resume == nullptr && shape.style > 0) fit_style_normalisation(prefixes, norm);
    const auto make = [&](const Normalisation& n) {
        Model coder;  // style_code needs only the shape's style count and the statistics
        coder.shape = shape;
        coder.norm = n;
        std::vector<Sequence> seqs;
        for (std::size_t i = 0; i < data.size(); ++i) seqs.push_back(make_vtp_sequence(data[i], n, style_code(coder, prefixes[i])));
        return seqs;
    };
    std::string digest = vtp_digest(data);
    if (shape.style > 0) {  // the codes' prefixes are part of the data: a checkpoint must see the same
        std::uint64_t h = fnv1a64(digest);
        for (const auto& p : prefixes) h = fnv1a64(std::to_string(p.size()) + ",", h);
        digest = detail::digest_text(h);
    }
    return detail::train_model("vtp", shape, norm, digest, make, data.size(), config, progress, stop, resume, init);
}

}  // namespace

DppTraining train_vtp_points(std::span<const std::vector<VtpPoint>> sequences, const Shape& shape, const TrainConfig& config,
                             const std::function<void(const EpochReport&)>& progress, const std::atomic<bool>* stop, const Model* resume,
                             std::span<const std::size_t> code_points) {
    return train_vtp_sequences(sequences, shape, config, progress, stop, resume, nullptr, code_points);
}

DppTraining adapt_vtp(const Model& base, std::span<const std::vector<VtpPoint>> sequences, const TrainConfig& config,
                      const std::function<void(const EpochReport&)>& progress, const std::atomic<bool>* stop,
                      std::span<const std::size_t> code_points) {
    return train_vtp_sequences(sequences, base.shape, config, progress, stop, nullptr, &base, code_points);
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
        if (pts.size() >= 2) seqs.push_back(make_vtp_sequence(pts, model.norm, style_code(model, pts)));
    }
    return evaluate_nll(model.net, seqs);
}

std::vector<VtpPoint> sample_points(Model& model, const TargetSampleOptions& o) {
    detail::Runner run(model, "vtp", "VTP", o.seed, o.bias);
    if (o.targets < 2) throw InputError("generate: at least 2 targets are needed");
    const Normalisation& n = model.norm;
    const std::vector<VtpPoint> prime = o.primes.empty() ? std::vector<VtpPoint>{} : chain_points(o.primes);
    // The style code of the primes (0, the training mean, without them) goes with every step.
    std::vector<float> x(3 + static_cast<std::size_t>(model.shape.style), 0.0f);
    if (!prime.empty()) {
        const std::vector<float> code = style_code(model, prime);
        std::copy(code.begin(), code.end(), x.begin() + 3);
    }
    std::vector<VtpPoint> out;
    out.reserve(o.targets);
    if (!prime.empty()) {
        for (const VtpPoint& p : prime) {
            vtp_input(p, n, x.data());
            run.step(x);
        }
    } else {
        out.push_back({Vec2{}, true});
        vtp_input(out.back(), n, x.data());
        run.step(x);
    }
    while (out.size() < o.targets) {
        const auto [z1, z2] = run.draw();
        VtpPoint p;
        p.dv = {detail::denormalise(z1, n, 0, -kMaxStep, kMaxStep, 0.0), detail::denormalise(z2, n, 1, -kMaxStep, kMaxStep, 0.0)};
        p.pen_up = run.pen_up();
        // The head draws Δv and the pen-up flag independently given the state, so a jump to the next
        // letter is sometimes drawn pen-down: a step longer than any pen-down step in the data is one.
        if (!p.pen_up && n.pen_down_step_max > 0.0 && norm(p.dv) > n.pen_down_step_max) p.pen_up = true;
        if (out.empty()) {
            // After a prime: the drawn jump leads to the new tag, which starts a gesture at the
            // origin; the network goes on from the jump (as after a letter of a training chain).
            p.pen_up = true;
            out.push_back({Vec2{}, true});
        } else {
            out.push_back(p);
        }
        vtp_input(p, n, x.data());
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
