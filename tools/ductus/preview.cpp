#include "preview.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <utility>

namespace ductus::cli {
namespace {

std::string fmt(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.2f", v);
    return buf;
}

std::string escape(const std::string& text) {
    std::string out;
    for (char c : text) {
        switch (c) {
            case '&': out += "&amp;"; break;
            case '<': out += "&lt;"; break;
            case '>': out += "&gt;"; break;
            case '"': out += "&quot;"; break;
            default: out += c;
        }
    }
    return out;
}

// Blue (slow) → green → red (fast).
std::string speed_colour(double fraction) {
    fraction = std::clamp(fraction, 0.0, 1.0);
    const double hue = 240.0 * (1.0 - fraction);
    char buf[48];
    std::snprintf(buf, sizeof buf, "hsl(%.0f,85%%,45%%)", hue);
    return buf;
}

struct Mapping {
    Vec2 lo, hi;
    double x0, y0, scale;  // pixel origin of (lo.x, hi.y) and px per unit
    [[nodiscard]] Vec2 map(Vec2 p) const { return {x0 + (p.x - lo.x) * scale, y0 + (hi.y - p.y) * scale}; }
};

void extend(Vec2& lo, Vec2& hi, Vec2 p) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) return;
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y)};
}

// Adds "Mx y" (first point) or "Lx y" to SVG path data, piece by piece: `"M" + fmt(…)` trips
// a GCC 12 -Wrestrict false positive.
void append_path_point(std::string& d, Vec2 q) {
    d += d.empty() ? 'M' : 'L';
    d += fmt(q.x);
    d += ' ';
    d += fmt(q.y);
}

/// Points closer than this (px) to the last one written are left out: a preview stays a few MB
/// however many samples the drawing has (the last point of a line is always written). Drawings
/// with more ink than kPreviewPoints such steps get a longer step.
constexpr double kPreviewStepPx = 0.75;
constexpr double kPreviewPoints = 400'000;

std::string polyline(const std::vector<Vec2>& pts, const Mapping& m, double step_px) {
    std::string d;
    Vec2 last{};
    for (std::size_t i = 0; i < pts.size(); ++i) {
        const Vec2 q = m.map(pts[i]);
        if (!d.empty() && i + 1 < pts.size() && distance(q, last) < step_px) continue;
        append_path_point(d, q);
        last = q;
    }
    return d;
}

}  // namespace

std::vector<std::vector<Vec2>> pen_down_polylines(const Trajectory& trajectory) {
    std::vector<std::vector<Vec2>> out;
    const Sample* prev = nullptr;
    for (const Sample& s : trajectory.samples) {
        if (!s.pen_down) {
            prev = nullptr;
            continue;
        }
        if (prev == nullptr || prev->segment != s.segment) out.emplace_back();
        out.back().push_back(s.position);
        prev = &s;
    }
    return out;
}

SpeedSeries speed_series(const Trajectory& trajectory, std::string label, std::string color) {
    SpeedSeries series{std::move(label), std::move(color), {}, {}};
    for (const Sample& s : trajectory.samples) {
        series.t.push_back(s.t);
        series.speed.push_back(s.pen_down ? norm(s.velocity) : 0.0);
    }
    return series;
}

Preview plan_preview(const Plan& plan, const Trajectory& trajectory, std::string title) {
    Preview p;
    p.title = std::move(title);
    PathLayer polygon{"virtual targets", "#999999", {}, 0.8, true, 0.8};
    PointLayer targets{"targets", "#d62728", {}, 2.5, true};
    for (const Gesture& g : plan.gestures) {
        polygon.polylines.push_back(g.targets);
        targets.points.insert(targets.points.end(), g.targets.begin(), g.targets.end());
    }
    p.paths.push_back(std::move(polygon));
    p.speed_coloured = trajectory;
    p.points.push_back(std::move(targets));
    p.speed_plots.push_back(speed_series(trajectory, "speed", "#1f77b4"));
    return p;
}

namespace {

/// The same picture with y negated, in place: machines whose y runs down the page are drawn as seen
/// from the front.
void mirror_y(Preview& p) {
    p.y_down = false;
    auto flip = [](Vec2 v) { return Vec2{v.x, -v.y}; };
    for (auto& layer : p.paths)
        for (auto& line : layer.polylines)
            for (Vec2& q : line) q = flip(q);
    if (p.speed_coloured)
        for (Sample& s : p.speed_coloured->samples) {
            s.position = flip(s.position);
            s.velocity = flip(s.velocity);
        }
    for (auto& layer : p.points)
        for (Vec2& q : layer.points) q = flip(q);
    if (p.frame) p.frame = Box{flip(Vec2{p.frame->min.x, p.frame->max.y}), flip(Vec2{p.frame->max.x, p.frame->min.y})};
}

}  // namespace

std::string render_svg(Preview&& preview) {
    if (preview.y_down) mirror_y(preview);
    return render_svg(std::as_const(preview));
}

std::string render_svg(const Preview& input) {
    if (input.y_down) {
        Preview mirrored = input;
        mirror_y(mirrored);
        return render_svg(std::as_const(mirrored));
    }
    const Preview& preview = input;
    constexpr double width = 900.0;
    constexpr double margin = 20.0;
    const double header = 30.0 + 16.0 * static_cast<double>(preview.notes.size());
    Vec2 lo{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
    Vec2 hi{-lo.x, -lo.y};
    for (const auto& layer : preview.paths)
        for (const auto& line : layer.polylines)
            for (Vec2 q : line) extend(lo, hi, q);
    if (preview.speed_coloured)
        for (const Sample& s : preview.speed_coloured->samples)
            if (s.pen_down) extend(lo, hi, s.position);
    for (const auto& layer : preview.points)
        for (Vec2 q : layer.points) extend(lo, hi, q);
    if (preview.frame) {
        extend(lo, hi, preview.frame->min);
        extend(lo, hi, preview.frame->max);
    }
    if (!(lo.x <= hi.x)) lo = hi = Vec2{0, 0};
    const double span = std::max({hi.x - lo.x, hi.y - lo.y, 1e-9});
    const double draw_w = width - 2 * margin;
    double scale = draw_w / std::max(hi.x - lo.x, span * 0.05);
    double draw_h = (hi.y - lo.y) * scale;
    if (draw_h > 700.0) {
        scale *= 700.0 / draw_h;
        draw_h = 700.0;
    }
    draw_h = std::max(draw_h, 20.0);
    const Mapping m{lo, hi, margin, header + margin, scale};
    // The step between written points: the pixel, or longer when the ink would need more points.
    double ink_px = 0.0;
    for (const auto& layer : preview.paths)
        for (const auto& line : layer.polylines)
            for (std::size_t i = 1; i < line.size(); ++i) ink_px += distance(line[i - 1], line[i]) * scale;
    if (preview.speed_coloured) {
        const auto& s = preview.speed_coloured->samples;
        for (std::size_t i = 1; i < s.size(); ++i)
            if (s[i].pen_down && s[i - 1].pen_down && s[i].segment == s[i - 1].segment) ink_px += distance(s[i - 1].position, s[i].position) * scale;
    }
    const double step_px = std::max(kPreviewStepPx, ink_px / kPreviewPoints);
    const bool has_plot = !preview.speed_plots.empty();
    const double plot_top = header + 2 * margin + draw_h;
    constexpr double plot_h = 200.0;
    const double height = plot_top + (has_plot ? plot_h + 3 * margin : margin);

    std::string svg = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" +
                      fmt(width) + "\" height=\"" + fmt(height) + "\" viewBox=\"0 0 " + fmt(width) + " " + fmt(height) +
                      "\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
    svg += "<text x=\"" + fmt(margin) + "\" y=\"20\" font-size=\"15\">" + escape(preview.title) + "</text>\n";
    for (std::size_t i = 0; i < preview.notes.size(); ++i)
        svg += "<text x=\"" + fmt(margin) + "\" y=\"" + fmt(38.0 + 16.0 * static_cast<double>(i)) + "\" fill=\"#444\">" +
               escape(preview.notes[i]) + "</text>\n";
    if (preview.frame) {
        const Vec2 a = m.map({preview.frame->min.x, preview.frame->max.y});
        const Vec2 b = m.map({preview.frame->max.x, preview.frame->min.y});
        svg += "<rect x=\"" + fmt(a.x) + "\" y=\"" + fmt(a.y) + "\" width=\"" + fmt(b.x - a.x) + "\" height=\"" +
               fmt(b.y - a.y) + "\" fill=\"none\" stroke=\"#bbb\" stroke-dasharray=\"6 3\"><title>work area</title></rect>\n";
    }
    for (const auto& layer : preview.paths) {
        svg += "<g fill=\"none\" stroke=\"" + layer.color + "\" stroke-width=\"" + fmt(layer.width) + "\" opacity=\"" +
               fmt(layer.opacity) + "\"" + (layer.dashed ? " stroke-dasharray=\"4 3\"" : "") + "><title>" +
               escape(layer.label) + "</title>\n";
        for (const auto& line : layer.polylines)
            if (!line.empty()) svg += "<path d=\"" + polyline(line, m, step_px) + "\"/>\n";
        svg += "</g>\n";
    }
    if (preview.speed_coloured) {
        double vmax = 0.0;
        for (const Sample& s : preview.speed_coloured->samples)
            if (s.pen_down) vmax = std::max(vmax, norm(s.velocity));
        svg += "<g fill=\"none\" stroke-width=\"2\" stroke-linecap=\"round\"><title>trajectory (colour = speed)</title>\n";
        const auto& samples = preview.speed_coloured->samples;
        // One path element per colour (21 speed bins); a piece continues its bin's polyline when it
        // starts where that one left off. Points closer than kPreviewStepPx to the last one written
        // are left out, so the file stays small however many samples the drawing has.
        constexpr int kBins = 21;
        std::vector<std::string> d(kBins);
        std::vector<Vec2> bin_end(kBins);
        std::vector<bool> bin_open(kBins, false);
        bool open = false;  // a run goes on from `last`
        Vec2 last{};
        double speed_sum = 0.0;
        int speeds = 0;
        for (std::size_t i = 1; i < samples.size(); ++i) {
            const Sample& a = samples[i - 1];
            const Sample& b = samples[i];
            if (!a.pen_down || !b.pen_down || a.segment != b.segment) {
                open = false;
                continue;
            }
            if (!open) {
                last = m.map(a.position);
                open = true;
                speed_sum = 0.0;
                speeds = 0;
            }
            speed_sum += 0.5 * (norm(a.velocity) + norm(b.velocity));
            ++speeds;
            const Vec2 q = m.map(b.position);
            const bool run_ends = i + 1 == samples.size() || !samples[i + 1].pen_down || samples[i + 1].segment != b.segment;
            if (!run_ends && distance(q, last) < step_px) continue;
            const double frac = vmax > 0 ? speed_sum / speeds / vmax : 0.0;
            const auto bin = std::clamp(static_cast<int>(std::lround(frac * (kBins - 1))), 0, kBins - 1);
            std::string& path = d[static_cast<std::size_t>(bin)];
            if (!bin_open[bin] || bin_end[bin] != last) path += "M" + fmt(last.x) + " " + fmt(last.y);
            path += "L" + fmt(q.x) + " " + fmt(q.y);
            bin_end[bin] = q;
            bin_open[bin] = true;
            last = q;
            speed_sum = 0.0;
            speeds = 0;
        }
        for (int bin = 0; bin < kBins; ++bin)
            if (!d[bin].empty())
                svg += "<path stroke=\"" + speed_colour(static_cast<double>(bin) / (kBins - 1)) + "\" d=\"" + d[bin] + "\"/>\n";
        svg += "</g>\n";
    }
    for (const auto& layer : preview.points) {
        svg += "<g><title>" + escape(layer.label) + "</title>\n";
        for (Vec2 q : layer.points) {
            const Vec2 c = m.map(q);
            svg += "<circle cx=\"" + fmt(c.x) + "\" cy=\"" + fmt(c.y) + "\" r=\"" + fmt(layer.radius) + "\" " +
                   (layer.hollow ? "fill=\"none\" stroke=\"" + layer.color + "\"" : "fill=\"" + layer.color + "\"") + "/>\n";
        }
        svg += "</g>\n";
    }
    if (has_plot) {
        double t0 = std::numeric_limits<double>::infinity();
        double t1 = -t0;
        double vmax = 0.0;
        for (const auto& s : preview.speed_plots) {
            for (double t : s.t) {
                t0 = std::min(t0, t);
                t1 = std::max(t1, t);
            }
            for (double v : s.speed)
                if (std::isfinite(v)) vmax = std::max(vmax, v);
        }
        if (!(t0 < t1)) t1 = t0 + 1.0;
        if (vmax <= 0.0) vmax = 1.0;
        const double left = margin + 40.0;
        const double right = width - margin;
        const double top = plot_top;
        const double bottom = plot_top + plot_h;
        auto px = [&](double t) { return left + (t - t0) / (t1 - t0) * (right - left); };
        auto py = [&](double v) { return bottom - v / vmax * (bottom - top); };
        svg += "<g><title>speed versus time</title>\n<rect x=\"" + fmt(left) + "\" y=\"" + fmt(top) + "\" width=\"" +
               fmt(right - left) + "\" height=\"" + fmt(plot_h) + "\" fill=\"none\" stroke=\"#ccc\"/>\n";
        svg += "<text x=\"" + fmt(left) + "\" y=\"" + fmt(bottom + 16) + "\">" + fmt(t0) + " s</text>\n";
        svg += "<text x=\"" + fmt(right) + "\" y=\"" + fmt(bottom + 16) + "\" text-anchor=\"end\">" + fmt(t1) + " s</text>\n";
        svg += "<text x=\"" + fmt(left - 4) + "\" y=\"" + fmt(top + 10) + "\" text-anchor=\"end\">" + fmt(vmax) + "</text>\n";
        svg += "<text x=\"" + fmt(left - 4) + "\" y=\"" + fmt(bottom) + "\" text-anchor=\"end\">0</text>\n";
        svg += "<text x=\"" + fmt(0.5 * (left + right)) + "\" y=\"" + fmt(bottom + 30) +
               "\" text-anchor=\"middle\">time (s) — speed (" + escape(preview.speed_unit) + ")</text>\n";
        double legend_y = top + 14;
        for (const auto& s : preview.speed_plots) {
            std::string d;
            const std::size_t n = std::min(s.t.size(), s.speed.size());
            const std::size_t stride = std::max<std::size_t>(1, n / 4000);
            for (std::size_t i = 0; i < n; i += stride)
                append_path_point(d, {px(s.t[i]), py(std::isfinite(s.speed[i]) ? s.speed[i] : 0.0)});
            svg += "<path fill=\"none\" stroke=\"" + s.color + "\" stroke-width=\"1.2\" d=\"" + d + "\"/>\n";
            svg += "<text x=\"" + fmt(right - 6) + "\" y=\"" + fmt(legend_y) + "\" text-anchor=\"end\" fill=\"" + s.color +
                   "\">" + escape(s.label) + "</text>\n";
            legend_y += 14;
        }
        svg += "</g>\n";
    }
    svg += "</svg>\n";
    return svg;
}

}  // namespace ductus::cli
