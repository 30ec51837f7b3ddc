// Reading and writing RMDN model files; every check names the byte, field or layer that is wrong.
#include "ductus/planner/rmdn_model.hpp"

#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>

#include "ductus/planner/errors.hpp"

namespace ductus::rmdn {
namespace {

static_assert(std::endian::native == std::endian::little, "model files are little-endian; add byte swapping for this target");
constexpr std::size_t kPreamble = 16;  // magic (8), version (4), header length (4)

template <class T>
void put(std::string& out, T v) {
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    out.append(b, sizeof(T));
}
template <class T>
T get(std::string_view in, std::size_t at) {
    T v;
    std::memcpy(&v, in.data() + at, sizeof(T));
    return v;
}

std::string hex64(std::uint64_t v) {
    char b[19];
    std::snprintf(b, sizeof b, "0x%016llx", static_cast<unsigned long long>(v));
    return b;
}

void put_floats(std::string& out, std::span<const float> v) {
    out.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(float));
}

}  // namespace

std::uint64_t fnv1a64(std::string_view bytes, std::uint64_t h) {
    for (unsigned char c : bytes) {
        h ^= c;
        h *= 0x100000001b3ULL;
    }
    return h;
}

std::string serialise_model(const Model& m) {
    using nlohmann::json;
    json blocks = json::array();
    for (const ParamBlock& b : m.net.blocks()) blocks.push_back({{"name", b.name}, {"rows", b.rows}, {"cols", b.cols}});
    const std::size_t n = m.net.params().size();
    json arrays = json::array({{{"name", "weights"}, {"count", n}}});
    json header{{"format", "ductus-rmdn"},
                {"kind", m.kind},
                {"architecture",
                 {{"cell", "lstm"}, {"gate_order", "i,f,o,g"}, {"peepholes", false}, {"head", m.shape.pen_head ? "bivariate-gmm+bernoulli" : "bivariate-gmm"},
                  {"pen_head", m.shape.pen_head}, {"style", m.shape.style}, {"inputs", m.shape.inputs}, {"hidden", m.shape.hidden}, {"layers", m.shape.layers}, {"mixtures", m.shape.mixtures}}},
                {"blocks", blocks},
                {"normalisation",
                 {{"mean", m.norm.mean}, {"scale", m.norm.scale}, {"dt_range", {m.norm.dt_min, m.norm.dt_max}},
                  {"theta_range", {m.norm.theta_min, m.norm.theta_max}}, {"dv_unit", "plan bounding-box diagonal"}}},
                {"training", m.training},
                {"data_digest", m.data_digest}};
    if (m.norm.pen_down_step_max > 0.0) header["normalisation"]["pen_down_step_max"] = m.norm.pen_down_step_max;
    if (m.shape.style > 0) {
        json names = json::array();
        for (std::string_view f : kStyleFeatureNames) names.push_back(std::string(f));
        header["normalisation"]["style_code"] = {{"features", names}, {"mean", m.norm.style_mean}, {"scale", m.norm.style_scale}};
    }
    if (m.checkpoint) {
        const TrainerState& c = *m.checkpoint;
        header["checkpoint"] = {{"epoch", c.epoch}, {"adam_t", c.adam.t}, {"best_validation", c.best_validation},
                                {"bad_epochs", c.bad_epochs}, {"rng", c.rng}};
        arrays.push_back({{"name", "adam_m"}, {"count", c.adam.m.size()}});
        arrays.push_back({{"name", "adam_v"}, {"count", c.adam.v.size()}});
        arrays.push_back({{"name", "best"}, {"count", c.best_params.size()}});
    }
    header["arrays"] = arrays;
    const std::string text = header.dump(1);
    std::string out(kModelMagic);
    put<std::uint32_t>(out, kModelVersion);
    put<std::uint32_t>(out, static_cast<std::uint32_t>(text.size()));
    out += text;
    put_floats(out, m.net.params());
    if (m.checkpoint) {
        put_floats(out, m.checkpoint->adam.m);
        put_floats(out, m.checkpoint->adam.v);
        put_floats(out, m.checkpoint->best_params);
    }
    put<std::uint64_t>(out, fnv1a64(out));
    return out;
}

Model parse_model(std::string_view in, std::string_view source, std::string_view expected_kind) {
    using nlohmann::json;
    const std::string src(source);
    auto fail = [&](const std::string& what) -> InputError { return InputError(src + ": " + what); };
    if (in.size() < kModelMagic.size() || in.substr(0, kModelMagic.size()) != kModelMagic)
        throw fail("not a ductus RMDN model (the file does not start with \"DUCTRMDN\")");
    if (in.size() < kPreamble)
        throw fail("truncated at byte " + std::to_string(in.size()) + " (the preamble needs " + std::to_string(kPreamble) + " bytes)");
    const auto version = get<std::uint32_t>(in, 8);
    if (version != kModelVersion)
        throw fail("unsupported version " + std::to_string(version) + " (this build reads version " + std::to_string(kModelVersion) + ")");
    const auto header_len = get<std::uint32_t>(in, 12);
    if (in.size() < kPreamble + header_len)
        throw fail("truncated at byte " + std::to_string(in.size()) + " (the JSON header ends at byte " +
                   std::to_string(kPreamble + header_len) + ")");
    json h;
    try {
        h = json::parse(in.substr(kPreamble, header_len));
    } catch (const json::exception& e) {
        throw fail(std::string("header is not valid JSON: ") + e.what());
    }
    // nlohmann's get<int>/get<size_t> silently cast negative or out-of-range numbers (UB for
    // floats): integer fields must be JSON integers within range.
    auto integer = [&](const json& obj, const char* key, const std::string& where) -> int {
        const json& v = obj.at(key);
        if (v.is_number_integer() && v.get<std::int64_t>() >= std::numeric_limits<int>::min() &&
            (v.is_number_unsigned() ? v.get<std::uint64_t>() <= static_cast<std::uint64_t>(std::numeric_limits<int>::max())
                                    : v.get<std::int64_t>() <= std::numeric_limits<int>::max()))
            return static_cast<int>(v.get<std::int64_t>());
        throw fail("header field '" + where + "': '" + key + "' must be an integer, found " + v.dump());
    };
    std::vector<std::pair<std::string, std::size_t>> arrays;
    std::size_t expected = kPreamble + header_len;
    try {
        for (const json& a : h.at("arrays")) {
            std::string name = a.at("name").get<std::string>();
            const json& c = a.at("count");
            if (!c.is_number_unsigned()) throw fail("header field 'arrays': 'count' must be a non-negative integer, found " + c.dump());
            // Compared with what is left of the file, so 4 × count cannot wrap around.
            const std::uint64_t count = c.get<std::uint64_t>();
            if (count > (in.size() - expected) / 4)
                throw fail("truncated at byte " + std::to_string(in.size()) + " (array '" + name + "' of " + std::to_string(count) +
                           " values does not fit)");
            arrays.emplace_back(std::move(name), static_cast<std::size_t>(count));
            expected += 4 * arrays.back().second;
        }
    } catch (const json::exception& e) {
        throw fail(std::string("header field 'arrays': ") + e.what());
    }
    expected += 8;
    if (in.size() < expected)
        throw fail("truncated at byte " + std::to_string(in.size()) + " (the header describes " + std::to_string(expected) + " bytes)");
    if (in.size() > expected)
        throw fail(std::to_string(in.size() - expected) + " unexpected bytes after byte " + std::to_string(expected));
    const auto stored = get<std::uint64_t>(in, expected - 8);
    const auto computed = fnv1a64(in.substr(0, expected - 8));
    if (stored != computed)
        throw fail("checksum mismatch (stored " + hex64(stored) + ", computed " + hex64(computed) + "): the file is corrupted");

    Model m;
    std::string field;
    try {
        field = "format";
        if (h.at("format").get<std::string>() != "ductus-rmdn") throw fail("header 'format' is not \"ductus-rmdn\"");
        field = "kind";
        m.kind = h.at("kind").get<std::string>();
        if (m.kind != "dpp" && m.kind != "vtp") throw fail("header 'kind' is \"" + m.kind + "\"; expected \"dpp\" or \"vtp\"");
        if (!expected_kind.empty() && m.kind != expected_kind)
            throw fail("this is a '" + m.kind + "' model; a '" + std::string(expected_kind) + "' model is needed here");
        field = "architecture";
        const json& a = h.at("architecture");
        m.shape = {integer(a, "inputs", field), integer(a, "hidden", field), integer(a, "layers", field),
                   integer(a, "mixtures", field), a.contains("pen_head") ? a.at("pen_head").get<bool>() : false};
        if (m.shape.pen_head != (m.kind == "vtp"))
            throw fail(std::string("architecture: a '") + m.kind + "' model " + (m.kind == "vtp" ? "needs" : "has no") + " a pen-up head");
        // Files written before the style code have no 'style' (state-only priming): 0.
        m.shape.style = a.contains("style") ? integer(a, "style", field) : 0;
        const int style_features = static_cast<int>(kStyleFeatureNames.size());
        if (m.kind == "dpp" && m.shape.style != 0) throw fail("architecture: a 'dpp' model has no style code ('style' is " + std::to_string(m.shape.style) + ")");
        if (m.kind == "vtp" && m.shape.style != 0 && m.shape.style != style_features)
            throw fail("architecture: a style code of " + std::to_string(m.shape.style) + " inputs; this build computes " + std::to_string(style_features));
        if (m.kind == "vtp" && m.shape.inputs != 3 + m.shape.style)
            throw fail("architecture: a 'vtp' model with " + std::to_string(m.shape.style) + " style inputs has " + std::to_string(3 + m.shape.style) +
                       " inputs; the file says " + std::to_string(m.shape.inputs));
        field = "normalisation";
        const json& n = h.at("normalisation");
        m.norm.mean = n.at("mean").get<std::array<double, 5>>();
        m.norm.scale = n.at("scale").get<std::array<double, 5>>();
        m.norm.dt_min = n.at("dt_range").at(0).get<double>();
        m.norm.dt_max = n.at("dt_range").at(1).get<double>();
        m.norm.theta_min = n.at("theta_range").at(0).get<double>();
        m.norm.theta_max = n.at("theta_range").at(1).get<double>();
        m.norm.pen_down_step_max = n.value("pen_down_step_max", 0.0);
        if (!std::isfinite(m.norm.pen_down_step_max) || m.norm.pen_down_step_max < 0.0)
            throw fail("header field 'normalisation': 'pen_down_step_max' must be a non-negative number");
        if (m.shape.style > 0) {
            field = "normalisation.style_code";
            if (!n.contains("style_code")) throw fail("header field 'normalisation': the architecture has a style code but 'style_code' is missing");
            const json& sc = n.at("style_code");
            std::vector<std::string> names = sc.at("features").get<std::vector<std::string>>();
            std::vector<std::string> ours(kStyleFeatureNames.begin(), kStyleFeatureNames.end());
            if (names != ours) throw fail("header field 'normalisation.style_code': features " + json(names).dump() + " are not the ones this build computes " + json(ours).dump());
            m.norm.style_mean = sc.at("mean").get<std::vector<double>>();
            m.norm.style_scale = sc.at("scale").get<std::vector<double>>();
            if (m.norm.style_mean.size() != ours.size() || m.norm.style_scale.size() != ours.size())
                throw fail("header field 'normalisation.style_code': 'mean' and 'scale' need " + std::to_string(ours.size()) + " values each");
            for (std::size_t k = 0; k < ours.size(); ++k)
                if (!std::isfinite(m.norm.style_mean[k]) || !(m.norm.style_scale[k] > 0.0) || !std::isfinite(m.norm.style_scale[k]))
                    throw fail("header field 'normalisation.style_code': feature '" + ours[k] + "' needs a finite mean and a positive scale");
        }
        field = "training";
        m.training = h.value("training", json::object());
        field = "data_digest";
        m.data_digest = h.value("data_digest", "");
    } catch (const json::exception& e) {
        throw fail("header field '" + field + "': " + e.what());
    }
    std::vector<ParamBlock> layout;
    try {
        layout = parameter_layout(m.shape);
    } catch (const std::invalid_argument& e) {
        throw fail(std::string("architecture: ") + e.what());
    }
    const auto blocks_it = h.find("blocks");
    if (blocks_it == h.end()) throw fail("header field 'blocks' is missing");
    const json& blocks = *blocks_it;
    if (!blocks.is_array() || blocks.size() != layout.size())
        throw fail("header 'blocks' lists " + std::to_string(blocks.is_array() ? blocks.size() : 0) + " parameter blocks; the architecture has " +
                   std::to_string(layout.size()));
    for (std::size_t k = 0; k < layout.size(); ++k) {
        if (!blocks[k].is_object()) throw fail("header 'blocks'[" + std::to_string(k) + "] is not an object");
        const auto dim = [&](const char* key) {
            const auto it = blocks[k].find(key);
            return it != blocks[k].end() && it->is_number_unsigned() ? it->get<std::size_t>() : std::size_t{0};
        };
        const auto rows = dim("rows");
        const auto cols = dim("cols");
        if (rows != layout[k].rows || cols != layout[k].cols) {
            const std::string what = layout[k].name.starts_with("head") ? "the output head (" + layout[k].name + ")"
                                                                         : "layer " + layout[k].name.substr(4, layout[k].name.find('.') - 4) + " (" + layout[k].name + ")";
            throw fail("shape of " + what + ": the file has " + std::to_string(rows) + "×" + std::to_string(cols) + ", the architecture needs " +
                       std::to_string(layout[k].rows) + "×" + std::to_string(layout[k].cols));
        }
    }
    const std::size_t needed = layout.back().offset + layout.back().size();
    for (const auto& [name, count] : arrays)
        if (name == "weights" && count != needed)
            throw fail("weights hold " + std::to_string(count) + " values; the architecture needs " + std::to_string(needed));
    m.net = Network<float>(m.shape);
    std::size_t at = kPreamble + header_len;
    auto read_floats = [&](std::size_t count) {
        std::vector<float> v(count);
        std::memcpy(v.data(), in.data() + at, count * sizeof(float));
        at += count * sizeof(float);
        return v;
    };
    std::optional<TrainerState> cp;
    if (h.contains("checkpoint")) {
        cp.emplace();
        const json& c = h["checkpoint"];
        try {
            cp->epoch = c.at("epoch").get<int>();
            cp->adam.t = c.at("adam_t").get<std::int64_t>();
            cp->best_validation = c.at("best_validation").is_null() ? std::numeric_limits<double>::infinity() : c.at("best_validation").get<double>();
            cp->bad_epochs = c.at("bad_epochs").get<int>();
            cp->rng = c.at("rng").get<std::string>();
        } catch (const json::exception& e) {
            throw fail(std::string("header field 'checkpoint': ") + e.what());
        }
    }
    for (const auto& [name, count] : arrays) {
        std::vector<float> v = read_floats(count);
        if (name == "weights") {
            if (count != m.net.params().size())
                throw fail("weights hold " + std::to_string(count) + " values; the architecture needs " + std::to_string(m.net.params().size()));
            std::copy(v.begin(), v.end(), m.net.params().begin());
        } else if (cp && name == "adam_m") {
            cp->adam.m = std::move(v);
        } else if (cp && name == "adam_v") {
            cp->adam.v = std::move(v);
        } else if (cp && name == "best") {
            cp->best_params = std::move(v);
        } else {
            throw fail("unknown array '" + name + "'");
        }
    }
    for (float p : m.net.params())
        if (!std::isfinite(p)) throw fail("weights contain a non-finite value");
    m.checkpoint = std::move(cp);
    return m;
}

}  // namespace ductus::rmdn
