// A controlled-style test bed for priming (issue 21): styles made by known transforms of the same
// letters, so a primed model's outputs can be scored against a known answer.
//  - shapes (VTP): every target of a letter mapped by a 2 × 2 matrix (shear x += s·y, rotation,
//    aspect); scored by the slant Sxy/Syy of the sampled pen-down steps (a shear by s adds s);
//  - dynamics (DPP): the same targets with Δt and θ drawn from two known distributions; scored by
//    attributing a stylised letter's mean Δt and mean θ to the nearest style.
// The fast cases check the style code and its model file; the trained ones ([train], ctest label
// "training") check that priming carries the style. DUCTUS_PRIMING_TABLE=1 prints the figures.
#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <random>
#include <string>

#include "ductus/planner/drawing_io.hpp"
#include "ductus/planner/errors.hpp"
#include "ductus/planner/reconstruct.hpp"
#include "ductus/planner/rmdn_dpp.hpp"
#include "ductus/planner/rmdn_model.hpp"
#include "ductus/planner/rmdn_vtp.hpp"

using namespace ductus;
using namespace ductus::rmdn;

namespace {

bool print_table() { return std::getenv("DUCTUS_PRIMING_TABLE") != nullptr; }

const std::vector<Plan>& letters(const std::string& writer) {
    static std::map<std::string, std::vector<Plan>> cache;
    auto& out = cache[writer];
    if (!out.empty()) return out;
    std::vector<std::filesystem::path> files;
    for (const auto& e : std::filesystem::directory_iterator(std::string(DUCTUS_SHARED_DATA_DIR) + "/handwriting/" + writer))
        if (e.path().extension() == ".gml") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    for (const auto& f : files) out.push_back(reconstruct(read_drawing_file(f.string())).plan);
    return out;
}

// Every target mapped by [[a, b], [c, d]] (about the origin; the VTP's units are relative).
Plan transformed(Plan p, double a, double b, double c, double d) {
    for (Gesture& g : p.gestures)
        for (Vec2& v : g.targets) v = {a * v.x + b * v.y, c * v.x + d * v.y};
    return p;
}
Plan sheared(const Plan& p, double s) { return transformed(p, 1, s, 0, 1); }

// The slant of a point sequence's pen-down steps: Σ dx·dy / Σ dy² (style feature 2, unclamped here),
// optionally of the steps up to `longest` only.
double slant(std::span<const VtpPoint> pts, double longest = 1e300) {
    double sxy = 0, syy = 0;
    for (std::size_t j = 1; j < pts.size(); ++j)
        if (!pts[j].pen_up && norm(pts[j].dv) <= longest) {
            sxy += pts[j].dv.x * pts[j].dv.y;
            syy += pts[j].dv.y * pts[j].dv.y;
        }
    return syy > 0 ? sxy / syy : 0.0;
}
double slant_of(const std::vector<Plan>& plans) {
    std::vector<VtpPoint> all;
    for (const Plan& p : plans) {
        const auto pts = vtp_points(p);
        all.insert(all.end(), pts.begin(), pts.end());
    }
    return slant(all);
}

}  // namespace

TEST_CASE("Style features: a shear by s adds s to the slant, a rotation turns the axis, an aspect changes it") {
    const std::vector<Plan>& js = letters("jules");
    const Plan& h = js[7];  // H
    const auto base = style_features(vtp_points(h));
    for (double s : {-0.6, 0.3, 0.6}) {
        const auto f = style_features(vtp_points(sheared(h, s)));
        CHECK(f[2] == Approx(base[2] + s).margin(1e-9));
        CHECK(f[3] == Approx(base[3]).margin(0.6 * std::abs(s)));  // log step: only the unit changes
    }
    // Rotating by 90° swaps Sxx and Syy: the axis cosine changes sign.
    const auto r = style_features(vtp_points(transformed(h, 0, -1, 1, 0)));
    CHECK(r[0] == Approx(-base[0]).margin(1e-9));
    // Doubling the width makes the steps more horizontal.
    const auto w = style_features(vtp_points(transformed(h, 2, 0, 0, 1)));
    CHECK(w[0] > base[0] + 0.2);
    CHECK(w[5] == Approx(base[5]));  // the pen-up rate is the letter's
    // No pen-down steps: every step feature is undefined, so the code is the training mean.
    const std::vector<VtpPoint> one{{Vec2{}, true}};
    const auto none = style_features(one);
    CHECK(std::isnan(none[0]));
    CHECK(std::isnan(none[2]));
}

TEST_CASE("Style code: a VTP with one round-trips through the model file, files without one load as state-only priming") {
    Model m;
    m.kind = "vtp";
    m.shape = Shape{3 + kStyleFeatures, 8, 1, 2, true, kStyleFeatures};
    m.net = Network<float>(m.shape);
    m.net.initialise(3);
    std::vector<std::vector<VtpPoint>> chains;
    for (const Plan& p : letters("jules")) chains.push_back(vtp_points(p));
    fit_style_normalisation(chains, m.norm);
    const std::string bytes = serialise_model(m);
    const Model back = parse_model(bytes, "styled.vtp", "vtp");
    CHECK(back.shape == m.shape);
    CHECK(back.norm.style_mean == m.norm.style_mean);
    CHECK(back.norm.style_scale == m.norm.style_scale);
    const auto code = style_code(back, vtp_points(sheared(letters("jules")[0], 0.6)));
    REQUIRE(code.size() == static_cast<std::size_t>(kStyleFeatures));
    CHECK(code[2] > 1.0);  // a slant far above the letters' mean
    // The longest pen-down step of the data is kept: longer sampled steps are drawn pen-up.
    double longest = 0;
    for (const auto& ch : chains)
        for (std::size_t j = 1; j < ch.size(); ++j)
            if (!ch[j].pen_up) longest = std::max(longest, norm(ch[j].dv));
    m.norm.pen_down_step_max = fit_vtp_normalisation(chains).pen_down_step_max;
    CHECK(m.norm.pen_down_step_max == longest);
    CHECK(parse_model(serialise_model(m), "styled.vtp").norm.pen_down_step_max == longest);
    // A file of the old form: no 'style' in the architecture, 3 inputs.
    Model old;
    old.kind = "vtp";
    old.shape = Shape{3, 8, 1, 2, true};
    old.net = Network<float>(old.shape);
    old.net.initialise(3);
    std::string text = serialise_model(old);
    const Model loaded = parse_model(text, "old.vtp", "vtp");
    CHECK(loaded.shape.style == 0);
    CHECK(loaded.norm.pen_down_step_max == 0.0);  // no rule for files without it
    CHECK(style_code(loaded, chains[0]).empty());
    CHECK(sample_points(const_cast<Model&>(loaded), {10, 1, 0.0, {}}).size() == 10);
    // A style code of another size, or inputs that do not match it, are refused by name.
    Model odd = m;
    odd.shape = Shape{3 + 4, 8, 1, 2, true, 4};
    odd.net = Network<float>(odd.shape);
    CHECK_THROWS_WITH(parse_model(serialise_model(odd), "odd.vtp"), Catch::Contains("odd.vtp: architecture: a style code of 4 inputs; this build computes 6"));
}

namespace {

// Two shape styles of the same letters: jules' 26 letters sheared by +s and by −s, each letter with
// `copies` offset copies; chains of 4 of one style. Primes: three of max's letters (shapes the
// model has not seen) in the style. Returns {mean slant retained, share of seeds with the right
// sign} per sign, after training with `training_seed`.
struct ShearResult {
    double style_slant[2]{}, mean_slant[2]{}, retained[2]{}, right_sign[2]{}, short_slant[2]{};
    double seconds = 0;
};

/// The shear bed's training settings (the CLI's acceptance options: seq 48, all epochs, no dropout).
TrainConfig shear_training(int epochs, std::uint64_t seed) {
    TrainConfig c;
    c.seq_length = 48;
    c.batch = 16;
    c.epochs = epochs;
    c.patience = epochs;
    c.keep = 1.0;
    c.learning_rate = 3e-3;
    c.seed = seed;
    return c;
}

/// The shear bed's two styles: jules' letters sheared by +0.6 and by −0.6, each with two jittered copies.
std::vector<std::vector<Plan>> sheared_groups() {
    const double s = 0.6;
    std::vector<std::vector<Plan>> groups(2);
    std::uint64_t seed = 100;
    for (std::size_t g = 0; g < 2; ++g)
        for (const Plan& p : letters("jules")) {
            const Plan q = sheared(p, g == 0 ? s : -s);
            groups[g].push_back(q);
            for (Plan& c : augment_targets(q, 2, 0.002, ++seed)) groups[g].push_back(std::move(c));
        }
    return groups;
}

ShearResult shear_bed(std::uint64_t training_seed, int style, int epochs, std::size_t seeds) {
    const double s = 0.6;
    const std::vector<std::vector<Plan>> groups = sheared_groups();
    std::vector<std::size_t> code_points;
    const auto chains = make_chains(groups, 4, 17, &code_points);
    const TrainConfig c = shear_training(epochs, training_seed);
    const auto t0 = std::chrono::steady_clock::now();
    Model m = train_vtp_points(chains, Shape{3 + style, 48, 2, 12, true, style}, c, {}, nullptr, nullptr, code_points).model;
    ShearResult r;
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const std::vector<Plan>& mx = letters("max");
    for (std::size_t g = 0; g < 2; ++g) {
        const double sign = g == 0 ? 1.0 : -1.0;
        std::vector<Plan> style_letters;
        for (const Plan& p : letters("jules")) style_letters.push_back(sheared(p, sign * s));
        r.style_slant[g] = slant_of(style_letters);
        double sum = 0, right = 0;
        for (std::size_t k = 0; k < seeds; ++k) {
            // Three of max's letters, sheared alike, as the prime (a different trio per seed).
            const std::vector<Plan> primes{sheared(mx[(3 * k) % 26], sign * s), sheared(mx[(3 * k + 1) % 26], sign * s),
                                           sheared(mx[(3 * k + 2) % 26], sign * s)};
            const auto pts = sample_points(m, {60, 1000 + k, 0.0, primes});
            const double sl = slant(pts);
            r.short_slant[g] += slant(pts, 0.3) / static_cast<double>(seeds);
            if (std::getenv("DUCTUS_PRIMING_STEPS") != nullptr)
                for (std::size_t j = 1; j < pts.size(); ++j)
                    if (!pts[j].pen_up && norm(pts[j].dv) > 0.3)
                        std::printf("  seed %zu sign %+.0f: pen-down step %zu of %.3f (%+.3f, %+.3f), next pen-up %d\n", k, sign, j, norm(pts[j].dv),
                                    pts[j].dv.x, pts[j].dv.y, j + 1 < pts.size() && pts[j + 1].pen_up ? 1 : 0);
            sum += sl;
            if (sl * sign > 0) ++right;
        }
        r.mean_slant[g] = sum / static_cast<double>(seeds);
        r.retained[g] = r.mean_slant[g] / r.style_slant[g];
        r.right_sign[g] = right / static_cast<double>(seeds);
        if (print_table())
            std::printf("shear bed: style code %d, training seed %llu, style %+.2f: slant %+.3f (%.0f %% retained; steps ≤ 0.3 only %+.3f), "
                        "right sign %.0f %%, %.1f s\n",
                        style, static_cast<unsigned long long>(training_seed), r.style_slant[g], r.mean_slant[g], 100 * r.retained[g],
                        r.short_slant[g], 100 * r.right_sign[g], r.seconds);
    }
    return r;
}

}  // namespace

TEST_CASE("VTP priming by a style code carries a shear style from three unseen letters", "[train]") {
    for (std::uint64_t training_seed : {1ULL, 2ULL}) {
        const ShearResult r = shear_bed(training_seed, kStyleFeatures, 60, 16);
        for (std::size_t g = 0; g < 2; ++g) {
            INFO("training seed " << training_seed << ", style " << r.style_slant[g] << ": mean slant " << r.mean_slant[g]);
            CHECK(r.retained[g] >= 0.6);
            CHECK(r.right_sign[g] >= 0.9);
        }
    }
}

namespace {

// Two dynamic styles over the same targets: Δt ~ N(0.5, 0.05), θ ~ N(+0.4, 0.08) and
// Δt ~ N(0.9, 0.05), θ ~ N(−0.2, 0.08).
constexpr double kStyleDt[2] = {0.5, 0.9};
constexpr double kStyleTheta[2] = {0.4, -0.2};

Plan with_dynamics(Plan p, std::size_t style, std::mt19937_64& rng) {
    std::normal_distribution<double> dt(kStyleDt[style], 0.05), th(kStyleTheta[style], 0.08);
    for (Gesture& g : p.gestures)
        for (StrokeParams& s : g.strokes) {
            s.dt = std::clamp(dt(rng), 0.05, 1.5);
            s.theta = th(rng);
        }
    return p;
}

// Mean Δt over strokes with an onset offset (not a gesture's first) and mean θ.
std::pair<double, double> dynamics_means(const Plan& p) {
    double dt = 0, th = 0, ndt = 0, nth = 0;
    for (const Gesture& g : p.gestures)
        for (std::size_t i = 0; i < g.strokes.size(); ++i) {
            if (i > 0) {
                dt += g.strokes[i].dt;
                ++ndt;
            }
            th += g.strokes[i].theta;
            ++nth;
        }
    return {ndt > 0 ? dt / ndt : 0.7, th / nth};
}

std::size_t nearest_style(const Plan& p) {
    const auto [dt, th] = dynamics_means(p);
    const double d0 = std::hypot(dt - kStyleDt[0], th - kStyleTheta[0]);
    const double d1 = std::hypot(dt - kStyleDt[1], th - kStyleTheta[1]);
    return d0 <= d1 ? 0 : 1;
}

}  // namespace

TEST_CASE("DPP priming on the controlled bed: stylised unseen letters take the primed dynamic style", "[train]") {
    // Train on letters A–M of both writers in both styles; stylise N–Z primed with an A–M example.
    std::mt19937_64 rng(5);
    std::vector<Plan> train, primes[2];
    for (const std::string writer : {"jules", "max"})
        for (std::size_t i = 0; i < 13; ++i)
            for (std::size_t s = 0; s < 2; ++s)
                for (int copy = 0; copy < 3; ++copy) {
                    Plan p = with_dynamics(letters(writer)[i], s, rng);
                    if (copy == 0 && i % 4 == 0) primes[s].push_back(p);
                    train.push_back(std::move(p));
                }
    TrainConfig c;
    c.seq_length = 64;
    c.epochs = 30;
    c.patience = 30;
    c.learning_rate = 3e-3;
    c.batch = 16;
    c.seed = 1;
    const auto t0 = std::chrono::steady_clock::now();
    Model m = train_dpp(train, Shape{5, 64, 2, 5}, c).model;
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::size_t hits[2]{}, cases[2]{};
    for (std::size_t s = 0; s < 2; ++s)
        for (std::size_t k = 0; k < primes[s].size(); ++k)
            for (std::size_t i = 13; i < 26; i += 2) {
                const Plan out = stylise(m, letters(k % 2 == 0 ? "jules" : "max")[i], PredictOptions{.seed = 7 + k, .prime = &primes[s][k]});
                ++cases[s];
                if (nearest_style(out) == s) ++hits[s];
            }
    if (print_table())
        std::printf("DPP bed: style A %zu/%zu, style B %zu/%zu attributed to the primed style; training %.1f s\n", hits[0], cases[0], hits[1],
                    cases[1], seconds);
    for (std::size_t s = 0; s < 2; ++s) {
        INFO("style " << s << ": " << hits[s] << " of " << cases[s]);
        CHECK(static_cast<double>(hits[s]) >= 0.95 * static_cast<double>(cases[s]));
    }
}

namespace {

// Σ E[dx·dy] and Σ E[dy²] of the head's mixture (data units, column statistics of `n`).
void predicted_moments(std::span<const float> y, int K, const Normalisation& n, double& sxy, double& syy) {
    double lse = -1e300;
    for (int k = 0; k < K; ++k) lse = std::max(lse, static_cast<double>(y[5 * K + k]));
    double z = 0;
    for (int k = 0; k < K; ++k) z += std::exp(y[5 * K + k] - lse);
    for (int k = 0; k < K; ++k) {
        const double pi = std::exp(y[5 * K + k] - lse) / z;
        const double m1 = y[k] * n.scale[0] + n.mean[0], m2 = y[K + k] * n.scale[1] + n.mean[1];
        const double s1 = std::exp(y[2 * K + k]) * n.scale[0], s2 = std::exp(y[3 * K + k]) * n.scale[1];
        const double rho = std::tanh(y[4 * K + k]);
        sxy += pi * (m1 * m2 + rho * s1 * s2);
        syy += pi * (m2 * m2 + s2 * s2);
    }
}

void input_of(const Model& m, const VtpPoint& p, std::span<const float> code, std::vector<float>& x) {
    x.assign(3 + code.size(), 0.0f);
    x[0] = static_cast<float>((p.dv.x - m.norm.mean[0]) / m.norm.scale[0]);
    x[1] = static_cast<float>((p.dv.y - m.norm.mean[1]) / m.norm.scale[1]);
    x[2] = p.pen_up ? 1.0f : 0.0f;
    std::copy(code.begin(), code.end(), x.begin() + 3);
}

}  // namespace

// Why state-only priming does not carry a shear (docs/rmdn.md, "Why the state does not carry a
// style"): teacher-forced, the predicted slant (sign folded: + is the letter's own shear) on an unseen sheared letter after a prime of the
// same shear and after one of the opposite shear, on its first 5 steps (only the prime can tell)
// and later (the letter's own steps tell); a nearest-mean probe of the last layer's h after the
// prime; and in sampling, how often the slant of the first 8 sampled steps has the prime's sign and
// the rest the first 8's sign. Hidden: run with
// DUCTUS_PRIMING_TABLE=1 build/tests/test_planner "[diagnostic]".
TEST_CASE("VTP priming diagnostic: what the state holds and what the first steps do", "[.][diagnostic][train]") {
    const double s = 0.6;
    const std::vector<std::vector<Plan>> groups = sheared_groups();
    std::vector<std::size_t> code_points;
    const auto chains = make_chains(groups, 4, 17, &code_points);
    const char* epochs_knob = std::getenv("DUCTUS_PRIMING_EPOCHS");
    const int epochs = epochs_knob != nullptr ? std::atoi(epochs_knob) : 60;
    for (int style : {0, kStyleFeatures}) {
        const TrainConfig c = shear_training(epochs, 1);
        Model m = train_vtp_points(chains, Shape{3 + style, 48, 2, 12, true, style}, c, {}, nullptr, nullptr, code_points).model;
        const int K = m.shape.mixtures;
        const std::vector<Plan>& mx = letters("max");
        double early[2][2][2]{}, late[2][2][2]{};  // [same/opposite prime][letter's shear +/−][sxy, syy]
        std::vector<std::vector<float>> h_after[2];
        std::vector<float> x, y(static_cast<std::size_t>(m.shape.outputs()));
        for (std::size_t i = 0; i < 26; ++i)
            for (std::size_t g = 0; g < 2; ++g) {
                const double sign = g == 0 ? 1.0 : -1.0;
                const Plan letter = sheared(mx[i], sign * s);
                for (std::size_t same = 0; same < 2; ++same) {
                    const double ps = same == 0 ? sign : -sign;
                    std::vector<Plan> primes{sheared(mx[(i + 7) % 26], ps * s), sheared(mx[(i + 14) % 26], ps * s), sheared(mx[(i + 21) % 26], ps * s), letter};
                    const auto pts = chain_points(primes);
                    const auto prime_len = chain_points(std::span<const Plan>(primes).first(3)).size();
                    const auto code = style_code(m, std::span<const VtpPoint>(pts).first(prime_len));
                    State<float> st = m.net.initial_state();
                    for (std::size_t j = 0; j + 1 < pts.size(); ++j) {
                        input_of(m, pts[j], code, x);
                        m.net.step(st, x, y);
                        if (j + 1 == prime_len && same == 0 && i % 2 == 0)
                            h_after[g].emplace_back(st.h.end() - m.shape.hidden, st.h.end());
                        if (j + 1 <= prime_len || pts[j + 1].pen_up) continue;  // only the letter's pen-down targets
                        auto& acc = j + 1 < prime_len + 6 ? early[same][g] : late[same][g];
                        double sxy = 0, syy = 0;
                        predicted_moments(y, K, m.norm, sxy, syy);
                        acc[0] += sign * sxy;  // folded: + is toward the letter's own shear
                        acc[1] += syy;
                    }
                }
            }
        // Nearest-mean probe, leave one out.
        std::size_t probe_hits = 0, probe_cases = 0;
        for (std::size_t g = 0; g < 2; ++g)
            for (std::size_t a = 0; a < h_after[g].size(); ++a) {
                double d[2]{};
                for (std::size_t q = 0; q < 2; ++q) {
                    std::vector<double> mean(h_after[q][0].size(), 0.0);
                    double count = 0;
                    for (std::size_t b = 0; b < h_after[q].size(); ++b) {
                        if (q == g && b == a) continue;
                        for (std::size_t u = 0; u < mean.size(); ++u) mean[u] += h_after[q][b][u];
                        ++count;
                    }
                    for (std::size_t u = 0; u < mean.size(); ++u) d[q] += std::pow(h_after[g][a][u] - mean[u] / count, 2);
                }
                ++probe_cases;
                if (d[g] < d[1 - g]) ++probe_hits;
            }
        // Sampling: sign of the first 8 sampled pen-down steps against the prime, and of the rest against the first 8.
        std::size_t first_right = 0, rest_follows = 0, runs = 0;
        for (std::size_t k = 0; k < 32; ++k) {
            const double sign = k % 2 == 0 ? 1.0 : -1.0;
            const std::vector<Plan> primes{sheared(mx[(3 * k) % 26], sign * s), sheared(mx[(3 * k + 1) % 26], sign * s),
                                           sheared(mx[(3 * k + 2) % 26], sign * s)};
            const auto pts = sample_points(m, {60, 2000 + k, 0.0, primes});
            std::vector<VtpPoint> head, rest;
            std::size_t down = 0;
            for (const VtpPoint& p : pts) {
                if (!p.pen_up) ++down;
                (down <= 8 ? head : rest).push_back(p);
            }
            const double a = slant(head), b = slant(rest);
            ++runs;
            if (a * sign > 0) ++first_right;
            if (a * b > 0) ++rest_follows;
        }
        if (print_table())
            std::printf("diagnostic, style code %d, %d epochs: predicted slant on the letter's first 5 steps after a same-shear prime %+.3f, "
                        "opposite %+.3f; later steps %+.3f / %+.3f (letters sheared +: %+.3f / %+.3f, later %+.3f / %+.3f; sheared −: %+.3f / %+.3f, "
                        "later %+.3f / %+.3f); probe of h after the prime %zu/%zu; sampled: first 8 steps with the prime's sign %zu/%zu, the rest "
                        "with the first 8's sign %zu/%zu\n",
                        style, epochs, (early[0][0][0] + early[0][1][0]) / (early[0][0][1] + early[0][1][1]),
                        (early[1][0][0] + early[1][1][0]) / (early[1][0][1] + early[1][1][1]), (late[0][0][0] + late[0][1][0]) / (late[0][0][1] + late[0][1][1]),
                        (late[1][0][0] + late[1][1][0]) / (late[1][0][1] + late[1][1][1]), early[0][0][0] / early[0][0][1], early[1][0][0] / early[1][0][1],
                        late[0][0][0] / late[0][0][1], late[1][0][0] / late[1][0][1], early[0][1][0] / early[0][1][1], early[1][1][0] / early[1][1][1],
                        late[0][1][0] / late[0][1][1], late[1][1][0] / late[1][1][1], probe_hits, probe_cases, first_right, runs, rest_follows, runs);
    }
}
