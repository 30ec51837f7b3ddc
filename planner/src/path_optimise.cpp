#include "ductus/planner/path_optimise.hpp"

#include <time.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "ductus/planner/errors.hpp"

namespace ductus {
namespace {

using Points = std::vector<TracePoint>;
constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

double path_length(const Points& p) {
    double total = 0.0;
    for (std::size_t i = 1; i < p.size(); ++i) total += distance(p[i - 1].position, p[i].position);
    return total;
}

double thread_cpu_seconds() {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

/// A static 2-d tree over points with removal (live counts per node let queries skip what is
/// used up), so greedy ordering, merging and neighbour lists stay O(n log n) however the points
/// cluster — a uniform grid degrades when most of the page is empty or ends pile up on one spot.
class PointTree {
public:
    struct Hit {
        double d2;
        std::uint32_t index;
        friend bool operator<(const Hit& a, const Hit& b) { return a.d2 < b.d2 || (a.d2 == b.d2 && a.index < b.index); }
    };

    explicit PointTree(std::vector<Vec2> points)
        : pts_(std::move(points)), perm_(pts_.size()), leaf_(pts_.size()), alive_(pts_.size(), 1) {
        std::iota(perm_.begin(), perm_.end(), 0U);
        nodes_.reserve(2 * pts_.size() / kLeaf + 2);
        if (!pts_.empty()) build(0, static_cast<std::uint32_t>(pts_.size()), kNone);
    }

    [[nodiscard]] bool alive(std::uint32_t i) const { return alive_[i] != 0; }
    [[nodiscard]] Vec2 point(std::uint32_t i) const { return pts_[i]; }

    void remove(std::uint32_t i) {
        if (!alive_[i]) return;
        alive_[i] = 0;
        for (std::uint32_t n = leaf_[i]; n != kNone; n = nodes_[n].parent) --nodes_[n].live;
    }

    /// The nearest live point (lowest index among equals), or kNone when none is left.
    [[nodiscard]] std::uint32_t nearest(Vec2 p) const {
        Hit best{std::numeric_limits<double>::infinity(), kNone};
        if (!nodes_.empty()) nearest_in(0, p, best);
        return best.index;
    }

    /// Up to k live points within max_dist of p for which accept(index) holds, nearest first
    /// (ties: lower index), into `out` (cleared first).
    template <class Accept>
    void k_nearest(Vec2 p, std::size_t k, double max_dist, const Accept& accept, std::vector<Hit>& out) const {
        out.clear();
        if (!nodes_.empty() && k > 0) k_nearest_in(0, p, k, max_dist * max_dist, accept, out);
    }

private:
    static constexpr std::uint32_t kLeaf = 8;
    struct Node {
        std::uint32_t lo, hi, left, right, parent, live;
        int axis;
        double split;
    };

    static double coord(Vec2 v, int axis) { return axis == 0 ? v.x : v.y; }

    std::uint32_t build(std::uint32_t lo, std::uint32_t hi, std::uint32_t parent) {
        const auto id = static_cast<std::uint32_t>(nodes_.size());
        nodes_.push_back({lo, hi, kNone, kNone, parent, hi - lo, 0, 0.0});
        if (hi - lo <= kLeaf) {
            for (std::uint32_t i = lo; i < hi; ++i) leaf_[perm_[i]] = id;
            return id;
        }
        Vec2 mn = pts_[perm_[lo]], mx = mn;
        for (std::uint32_t i = lo; i < hi; ++i) {
            const Vec2 v = pts_[perm_[i]];
            mn = {std::min(mn.x, v.x), std::min(mn.y, v.y)};
            mx = {std::max(mx.x, v.x), std::max(mx.y, v.y)};
        }
        const int axis = (mx.x - mn.x) >= (mx.y - mn.y) ? 0 : 1;
        const std::uint32_t mid = lo + (hi - lo) / 2;
        std::nth_element(perm_.begin() + lo, perm_.begin() + mid, perm_.begin() + hi, [&](std::uint32_t a, std::uint32_t b) {
            const double ca = coord(pts_[a], axis), cb = coord(pts_[b], axis);
            return ca < cb || (ca == cb && a < b);
        });
        const double split = coord(pts_[perm_[mid]], axis);
        const std::uint32_t left = build(lo, mid, id);
        const std::uint32_t right = build(mid, hi, id);
        Node& n = nodes_[id];
        n.left = left;
        n.right = right;
        n.axis = axis;
        n.split = split;
        return id;
    }

    void nearest_in(std::uint32_t id, Vec2 p, Hit& best) const {
        const Node& n = nodes_[id];
        if (n.live == 0) return;
        if (n.left == kNone) {
            for (std::uint32_t i = n.lo; i < n.hi; ++i) {
                const std::uint32_t k = perm_[i];
                if (!alive_[k]) continue;
                const Vec2 d = pts_[k] - p;
                const Hit h{dot(d, d), k};
                if (h < best) best = h;
            }
            return;
        }
        const double diff = coord(p, n.axis) - n.split;
        nearest_in(diff < 0 ? n.left : n.right, p, best);
        if (diff * diff <= best.d2) nearest_in(diff < 0 ? n.right : n.left, p, best);
    }

    template <class Accept>
    void k_nearest_in(std::uint32_t id, Vec2 p, std::size_t k, double max_d2, const Accept& accept, std::vector<Hit>& out) const {
        const Node& n = nodes_[id];
        if (n.live == 0) return;
        if (n.left == kNone) {
            for (std::uint32_t i = n.lo; i < n.hi; ++i) {
                const std::uint32_t j = perm_[i];
                if (!alive_[j]) continue;
                const Vec2 d = pts_[j] - p;
                const Hit h{dot(d, d), j};
                if (h.d2 > max_d2 || (out.size() == k && !(h < out.back())) || !accept(j)) continue;
                if (out.size() == k) out.pop_back();
                out.insert(std::upper_bound(out.begin(), out.end(), h), h);
            }
            return;
        }
        const double diff = coord(p, n.axis) - n.split;
        k_nearest_in(diff < 0 ? n.left : n.right, p, k, max_d2, accept, out);
        const double bound = out.size() == k ? std::min(max_d2, out.back().d2) : max_d2;
        if (diff * diff <= bound) k_nearest_in(diff < 0 ? n.right : n.left, p, k, max_d2, accept, out);
    }

    std::vector<Vec2> pts_;
    std::vector<std::uint32_t> perm_;
    std::vector<std::uint32_t> leaf_;
    std::vector<std::uint8_t> alive_;
    std::vector<Node> nodes_;
};

/// Kept input strokes drawn as one pen-down, and where they came from (for the statistics).
struct Chain {
    Points points;
    std::uint32_t layer = 0;
    std::size_t members = 1;   ///< input strokes in it
    std::size_t reversed = 0;  ///< of which drawn against their file direction
    bool rotated = false;      ///< a closed chain that now starts at another vertex

    [[nodiscard]] Vec2 front() const { return points.front().position; }
    [[nodiscard]] Vec2 back() const { return points.back().position; }
    void reverse() {
        std::reverse(points.begin(), points.end());
        reversed = members - reversed;
    }
    /// Appends `next`; its first point is dropped as join_adjoining does (it lies within the
    /// tolerance of our last one).
    void append(Chain&& next) {
        points.insert(points.end(), std::make_move_iterator(next.points.begin() + 1), std::make_move_iterator(next.points.end()));
        members += next.members;
        reversed += next.reversed;
    }
};

bool is_closed(const Chain& c, double tol) { return c.points.size() >= 3 && distance(c.front(), c.back()) <= tol; }

/// Starts the closed chain at vertex k; the closing point is kept once when first and last are
/// equal, else the small closing gap (≤ tolerance) is drawn.
void rotate_closed(Chain& c, std::size_t k) {
    if (k == 0 || k + 1 >= c.points.size()) return;
    Points r(c.points.begin() + static_cast<std::ptrdiff_t>(k), c.points.end());
    const std::size_t from = c.points.front().position == c.points.back().position ? 1 : 0;
    r.insert(r.end(), c.points.begin() + static_cast<std::ptrdiff_t>(from), c.points.begin() + static_cast<std::ptrdiff_t>(k) + 1);
    c.points = std::move(r);
    c.rotated = true;
}

// ---- duplicates -------------------------------------------------------------------------------

/// Every point of `a` (vertices, and samples along its segments at most the tolerance apart, at
/// most 64 a segment) lies within `tol` of the polyline `b`. Duplicates follow each other, so the
/// search starts around the segment of `b` that matched last and scans all of `b` only on a miss.
bool lies_within(const Points& a, const Points& b, double tol) {
    if (b.size() == 1) {
        return std::all_of(a.begin(), a.end(), [&](const TracePoint& p) { return distance(p.position, b[0].position) <= tol; });
    }
    const std::size_t segments = b.size() - 1;
    std::size_t last = 0;
    auto near = [&](Vec2 q) {
        const std::size_t lo = last >= 4 ? last - 4 : 0, hi = std::min(segments, last + 5);
        for (std::size_t s = lo; s < hi; ++s)
            if (segment_distance(q, b[s].position, b[s + 1].position) <= tol) return last = s, true;
        for (std::size_t s = 0; s < segments; ++s)
            if (segment_distance(q, b[s].position, b[s + 1].position) <= tol) return last = s, true;
        return false;
    };
    if (!near(a[0].position)) return false;
    for (std::size_t i = 1; i < a.size(); ++i) {
        const Vec2 p = a[i - 1].position, q = a[i].position;
        const double len = distance(p, q);
        const int samples = tol > 0.0 ? static_cast<int>(std::min(64.0, std::ceil(len / tol))) : 1;
        for (int s = 1; s <= samples; ++s)
            if (!near(p + (static_cast<double>(s) / samples) * (q - p))) return false;
    }
    return true;
}

bool is_duplicate(const Points& a, const Points& b, double tol) {
    const bool same = distance(a.front().position, b.front().position) <= tol && distance(a.back().position, b.back().position) <= tol;
    const bool reversed = distance(a.front().position, b.back().position) <= tol && distance(a.back().position, b.front().position) <= tol;
    return (same || reversed) && lies_within(a, b, tol) && lies_within(b, a, tol);
}

/// Kept strokes by the pair of cells their two ends fall in. Cells are twice the tolerance wide, so
/// a point within the tolerance of p lies in the 2×2 block of cells around p's nearest cell corner.
class EndPairIndex {
public:
    explicit EndPairIndex(double tol) : cell_(tol > 0.0 ? 2.0 * tol : 1.0) {}

    void insert(const Points& p, std::uint32_t id) { cells_[key(cell_of(p.front().position), cell_of(p.back().position))].push_back(id); }

    template <class Visit>
    void candidates(const Points& p, const Visit& visit) const {
        for (const Cell& a : block(p.front().position))
            for (const Cell& b : block(p.back().position))
                if (const auto it = cells_.find(key(a, b)); it != cells_.end())
                    for (const std::uint32_t id : it->second) visit(id);
    }

private:
    using Cell = std::pair<std::int64_t, std::int64_t>;
    Cell cell_of(Vec2 v) const { return {static_cast<std::int64_t>(std::floor(v.x / cell_)), static_cast<std::int64_t>(std::floor(v.y / cell_))}; }
    std::array<Cell, 4> block(Vec2 v) const {
        const auto x = static_cast<std::int64_t>(std::floor(v.x / cell_ - 0.5)), y = static_cast<std::int64_t>(std::floor(v.y / cell_ - 0.5));
        return {Cell{x, y}, Cell{x + 1, y}, Cell{x, y + 1}, Cell{x + 1, y + 1}};
    }
    /// Either order of the ends gives the same key, so reversed duplicates are found too.
    static std::uint64_t key(Cell a, Cell b) {
        if (b < a) std::swap(a, b);
        auto mix = [](std::uint64_t h, std::uint64_t v) {
            h ^= v + 0x9e3779b97f4a7c15ULL + (h << 6) + (h >> 2);
            return h * 0xbf58476d1ce4e5b9ULL;
        };
        std::uint64_t h = 0;
        for (const std::int64_t v : {a.first, a.second, b.first, b.second}) h = mix(h, static_cast<std::uint64_t>(v));
        return h;
    }
    double cell_;
    std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> cells_;
};

/// The non-empty input strokes to keep, in file order. A stroke is dropped when it duplicates an
/// earlier kept one, unless its predecessor (among those kept) and its successor both continue it
/// and not each other: dropping it would split a file-adjacent join, and the result must never
/// have more pen-downs than join_adjoining of the input.
std::vector<std::uint32_t> drop_duplicates(const std::vector<const Points*>& strokes, double tol, std::size_t& dropped) {
    std::vector<std::uint32_t> kept;
    kept.reserve(strokes.size());
    EndPairIndex index(tol);
    auto continues = [&](const Points& a, const Points& b) { return distance(a.back().position, b.front().position) <= tol; };
    for (std::uint32_t i = 0; i < strokes.size(); ++i) {
        const Points& s = *strokes[i];
        bool duplicate = false;
        index.candidates(s, [&](std::uint32_t k) { duplicate = duplicate || is_duplicate(s, *strokes[kept[k]], tol); });
        if (duplicate) {
            const Points* prev = kept.empty() ? nullptr : strokes[kept.back()];
            const Points* next = i + 1 < strokes.size() ? strokes[i + 1] : nullptr;
            const bool splits = prev && next && continues(*prev, s) && continues(s, *next) && !continues(*prev, *next);
            if (!splits) {
                ++dropped;
                continue;
            }
        }
        index.insert(s, static_cast<std::uint32_t>(kept.size()));
        kept.push_back(i);
    }
    return kept;
}

// ---- joining ----------------------------------------------------------------------------------

/// join_adjoining's rule over the kept strokes: each joins the previous when it starts within
/// `tol` of where that one ends.
std::vector<Chain> join_file_adjacent(const std::vector<const Points*>& strokes, const std::vector<std::uint32_t>& kept,
                                      const std::vector<std::uint32_t>& layers, double tol, bool join) {
    std::vector<Chain> chains;
    for (const std::uint32_t i : kept) {
        Chain c{*strokes[i], layers[i]};
        if (join && !chains.empty() && distance(chains.back().back(), c.front()) <= tol)
            chains.back().append(std::move(c));
        else
            chains.push_back(std::move(c));
    }
    return chains;
}

struct UnionFind {
    std::vector<std::uint32_t> parent;
    explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0U); }
    std::uint32_t find(std::uint32_t x) {
        while (parent[x] != x) x = parent[x] = parent[parent[x]];
        return x;
    }
};

/// Joins chains whose ends meet within `tol`, either end, reversing as needed. End 2c is chain
/// c's first point, 2c+1 its last. Candidate pairs come from the tree (a few nearest ends within
/// the tolerance each, so a point where thousands of ends meet stays linear); they are taken
/// shortest gap first, ties by lower end numbers (file order), which settles T-junctions: where
/// three ends meet, the two closest (or earliest in the file) join and the third stays an end.
/// A join that would close a ring of chains is skipped (the ring is a closed path already).
/// Rounds repeat among the ends left until one joins nothing.
std::vector<Chain> merge_ends(std::vector<Chain> chains, double tol) {
    const auto n = static_cast<std::uint32_t>(chains.size());
    std::vector<Vec2> ends(2 * static_cast<std::size_t>(n));
    for (std::uint32_t c = 0; c < n; ++c) {
        ends[2 * c] = chains[c].front();
        ends[2 * c + 1] = chains[c].back();
    }
    PointTree tree(ends);
    UnionFind sets(n);
    std::vector<std::uint32_t> mate(ends.size(), kNone);
    std::vector<PointTree::Hit> hits;
    struct Pair {
        double d2;
        std::uint32_t a, b;
    };
    std::vector<Pair> pairs;
    for (int round = 0; round < 64; ++round) {
        pairs.clear();
        for (std::uint32_t e = 0; e < ends.size(); ++e) {
            if (!tree.alive(e)) continue;
            const std::uint32_t own = sets.find(e / 2);
            tree.k_nearest(ends[e], 4, tol, [&](std::uint32_t f) { return f / 2 != e / 2 && sets.find(f / 2) != own; }, hits);
            for (const auto& h : hits) pairs.push_back({h.d2, std::min(e, h.index), std::max(e, h.index)});
        }
        std::sort(pairs.begin(), pairs.end(), [](const Pair& x, const Pair& y) {
            return x.d2 < y.d2 || (x.d2 == y.d2 && (x.a < y.a || (x.a == y.a && x.b < y.b)));
        });
        std::size_t joins = 0;
        for (const Pair& p : pairs) {
            if (mate[p.a] != kNone || mate[p.b] != kNone) continue;
            const std::uint32_t ra = sets.find(p.a / 2), rb = sets.find(p.b / 2);
            if (ra == rb) continue;
            sets.parent[ra] = rb;
            mate[p.a] = p.b;
            mate[p.b] = p.a;
            tree.remove(p.a);
            tree.remove(p.b);
            ++joins;
        }
        if (joins == 0) break;
    }
    // Walk each component from one free end; components in order of their first chain in the
    // file, which is drawn in its file direction.
    std::vector<Chain> out;
    std::vector<std::uint8_t> done(n, 0);
    for (std::uint32_t c = 0; c < n; ++c) {
        if (done[c]) continue;
        std::uint32_t e = 2 * c;  // walk back from c's first point to the component's free end
        while (mate[e] != kNone) e = mate[e] ^ 1U;
        Chain merged;
        bool first = true;
        for (;;) {
            const std::uint32_t d = e / 2;
            done[d] = 1;
            Chain piece = std::move(chains[d]);
            if (e % 2 == 1) piece.reverse();
            if (first)
                merged = std::move(piece);
            else
                merged.append(std::move(piece));
            first = false;
            const std::uint32_t next = mate[e ^ 1U];
            if (next == kNone) break;
            e = next;
        }
        out.push_back(std::move(merged));
    }
    return out;
}

// ---- filter and simplify ----------------------------------------------------------------------

/// Douglas–Peucker with an explicit stack: every dropped point lies within `eps` of the chord that
/// replaces it, and every chord point within `eps` of the original.
void simplify_points(Points& p, double eps) {
    if (p.size() <= 2) return;
    std::vector<std::uint8_t> keep(p.size(), 0);
    keep.front() = keep.back() = 1;
    std::vector<std::pair<std::size_t, std::size_t>> stack{{0, p.size() - 1}};
    while (!stack.empty()) {
        const auto [i, j] = stack.back();
        stack.pop_back();
        double worst = -1.0;
        std::size_t at = i;
        for (std::size_t k = i + 1; k < j; ++k) {
            const double d = segment_distance(p[k].position, p[i].position, p[j].position);
            if (d > worst) worst = d, at = k;
        }
        if (worst > eps) {
            keep[at] = 1;
            stack.push_back({i, at});
            stack.push_back({at, j});
        }
    }
    std::size_t w = 0;
    for (std::size_t k = 0; k < p.size(); ++k)
        if (keep[k]) p[w++] = p[k];
    p.resize(w);
}

/// Drops chains drawn shorter than min_length (counting their strokes into `filtered`) and
/// simplifies the rest.
void filter_and_simplify(std::vector<Chain>& chains, const PathOptimiseOptions& o, std::size_t& filtered) {
    if (o.min_length > 0.0) {
        std::erase_if(chains, [&](const Chain& c) {
            const bool drop = path_length(c.points) < o.min_length;
            if (drop) filtered += c.members;
            return drop;
        });
    }
    if (o.simplify > 0.0)
        for (Chain& c : chains) simplify_points(c.points, o.simplify);
}

// ---- ordering ---------------------------------------------------------------------------------

/// Greedy nearest entry from `start`: an open chain may be entered at either end (reversed when at
/// its last point), a closed one, with reloop, at any vertex but its last (which is its first).
std::vector<Chain> greedy_order(std::vector<Chain> chains, Vec2 start, const PathOptimiseOptions& o) {
    std::vector<Vec2> at;
    std::vector<std::uint32_t> chain_of, vertex_of, first_entry(chains.size() + 1);
    for (std::uint32_t c = 0; c < chains.size(); ++c) {
        first_entry[c] = static_cast<std::uint32_t>(at.size());
        const Points& p = chains[c].points;
        const bool loop = o.reloop && is_closed(chains[c], o.merge_tolerance);
        const std::size_t last = p.size() - 1;
        for (std::size_t v = 0; v <= last; ++v) {
            if (loop ? v == last : (v != 0 && v != last)) continue;
            at.push_back(p[v].position);
            chain_of.push_back(c);
            vertex_of.push_back(static_cast<std::uint32_t>(v));
        }
    }
    first_entry[chains.size()] = static_cast<std::uint32_t>(at.size());
    PointTree tree(at);
    std::vector<Chain> out;
    out.reserve(chains.size());
    Vec2 pen = start;
    for (std::size_t n = 0; n < chains.size(); ++n) {
        const std::uint32_t e = tree.nearest(pen);
        const std::uint32_t c = chain_of[e];
        for (std::uint32_t k = first_entry[c]; k < first_entry[c + 1]; ++k) tree.remove(k);
        Chain ch = std::move(chains[c]);
        if (o.reloop && is_closed(ch, o.merge_tolerance))
            rotate_closed(ch, vertex_of[e]);
        else if (vertex_of[e] != 0)
            ch.reverse();
        pen = ch.back();
        out.push_back(std::move(ch));
    }
    return out;
}

/// 2-opt and Or-opt over the chain sequence, with reversal: the drawing is a path from `start`
/// with a free end, so a move is priced by the pen-up links it removes and adds. Candidate links
/// come from each end's nearest ends (a static list), so a sweep is linear in the chains; moves
/// are taken first-improvement. The pass stops at a local optimum, after a work limit that grows
/// with the input (deterministic), or when the CPU budget runs out (machine-dependent; reported).
class Improver {
public:
    Improver(std::vector<Chain>& chains, Vec2 start, double budget_s) : chains_(chains), start_(start), budget_s_(budget_s) {
        n_ = static_cast<std::uint32_t>(chains.size());
        order_.resize(n_);
        where_.resize(n_);
        flip_.assign(n_, 0);
        std::iota(order_.begin(), order_.end(), 0U);
        std::iota(where_.begin(), where_.end(), 0U);
        std::vector<Vec2> ends(2 * static_cast<std::size_t>(n_) + 1);
        double lo_x = start.x, hi_x = start.x, lo_y = start.y, hi_y = start.y;
        for (std::uint32_t c = 0; c < n_; ++c) {
            ends[2 * c] = chains[c].front();
            ends[2 * c + 1] = chains[c].back();
            for (const Vec2 v : {ends[2 * c], ends[2 * c + 1]}) {
                lo_x = std::min(lo_x, v.x), hi_x = std::max(hi_x, v.x);
                lo_y = std::min(lo_y, v.y), hi_y = std::max(hi_y, v.y);
            }
        }
        ends[2 * static_cast<std::size_t>(n_)] = start;
        eps_ = 1e-12 * (std::hypot(hi_x - lo_x, hi_y - lo_y) + 1.0);
        ends_ = ends;
        PointTree tree(std::move(ends));
        neighbours_.resize(ends_.size() * kNeighbours, kNone);
        std::vector<PointTree::Hit> hits;
        for (std::uint32_t e = 0; e < ends_.size(); ++e) {
            tree.k_nearest(ends_[e], kNeighbours, std::numeric_limits<double>::infinity(),
                           [&](std::uint32_t f) { return f / 2 != e / 2; }, hits);
            for (std::size_t k = 0; k < hits.size(); ++k) neighbours_[e * kNeighbours + k] = hits[k].index;
        }
    }

    /// Runs the pass; the chains come back in the new order, flipped where the pass reversed them.
    /// A queue of chains to look at (don't-look bits): a chain leaves it when no move around it
    /// helps and comes back when a move changes one of its links, so work follows the moves
    /// rather than repeated sweeps over the whole drawing.
    void run(std::size_t& moves, bool& out_of_time) {
        const double t0 = thread_cpu_seconds();
        const std::uint64_t work_limit = kWorkPerChain * (static_cast<std::uint64_t>(n_) + 1000);
        std::uint64_t work = 0, next_clock = kClockEvery;
        queued_.assign(n_, 1);
        queue_.assign(order_.begin(), order_.end());
        for (std::size_t head = 0; head < queue_.size() && work < work_limit; ++head) {
            if (work >= next_clock) {
                next_clock = work + kClockEvery;
                if (thread_cpu_seconds() - t0 > budget_s_) {
                    out_of_time = true;
                    break;
                }
            }
            const std::uint32_t c = queue_[head];
            queued_[c] = 0;
            if (try_moves(where_[c], work)) ++moves;
            if (head > n_ && 2 * head > queue_.size()) {  // keep the queue's memory proportional to n
                queue_.erase(queue_.begin(), queue_.begin() + static_cast<std::ptrdiff_t>(head) + 1);
                head = static_cast<std::size_t>(-1);
            }
        }
        std::vector<Chain> out;
        out.reserve(n_);
        for (const std::uint32_t c : order_) {
            if (flip_[c]) chains_[c].reverse();
            out.push_back(std::move(chains_[c]));
        }
        chains_ = std::move(out);
    }

private:
    static constexpr std::size_t kNeighbours = 8;
    static constexpr std::uint64_t kWorkPerChain = 3000;  // candidate evaluations and moved entries
    static constexpr std::uint64_t kClockEvery = 1 << 14;

    /// Euclidean distance without std::hypot's overflow care (coordinates are bounded), which
    /// dominated the pass's time.
    static double link(Vec2 a, Vec2 b) { return std::sqrt((a.x - b.x) * (a.x - b.x) + (a.y - b.y) * (a.y - b.y)); }
    [[nodiscard]] std::uint32_t start_id() const { return 2 * n_; }
    /// Whether end id is where its chain is left (its exit) in the current orientation.
    [[nodiscard]] bool is_exit(std::uint32_t id) const { return id == start_id() || (((id & 1U) != 0) != (flip_[id / 2] != 0)); }
    [[nodiscard]] Vec2 entry(std::uint32_t c) const { return ends_[2 * c + (flip_[c] ? 1 : 0)]; }
    [[nodiscard]] Vec2 exit(std::uint32_t c) const { return ends_[2 * c + (flip_[c] ? 0 : 1)]; }
    /// Exit of the chain at position p, the start for p = −1.
    [[nodiscard]] Vec2 exit_at(std::int64_t p) const { return p < 0 ? start_ : exit(order_[static_cast<std::size_t>(p)]); }
    [[nodiscard]] Vec2 entry_at(std::int64_t p) const { return entry(order_[static_cast<std::size_t>(p)]); }
    [[nodiscard]] std::uint32_t at_or_none(std::int64_t p) const {
        return p < 0 || p >= static_cast<std::int64_t>(n_) ? kNone : order_[static_cast<std::size_t>(p)];
    }
    [[nodiscard]] std::int64_t pos(std::uint32_t id) const { return id == start_id() ? std::int64_t{-1} : std::int64_t{where_[id / 2]}; }

    void reverse_range(std::int64_t a, std::int64_t b, std::uint64_t& work) {  // positions a…b inclusive
        std::reverse(order_.begin() + a, order_.begin() + b + 1);
        for (std::int64_t i = a; i <= b; ++i) {
            const std::uint32_t c = order_[static_cast<std::size_t>(i)];
            flip_[c] ^= 1U;
            where_[c] = static_cast<std::uint32_t>(i);
        }
        work += static_cast<std::uint64_t>(b - a + 1);
    }

    /// Moves the chain at p to just after position q (q ≠ p; −1: the front).
    void move_after(std::int64_t p, std::int64_t q, std::uint64_t& work) {
        const std::int64_t lo = std::min(p, q + 1), hi = std::max(p, q);
        if (q < p)
            std::rotate(order_.begin() + q + 1, order_.begin() + p, order_.begin() + p + 1);
        else
            std::rotate(order_.begin() + p, order_.begin() + p + 1, order_.begin() + q + 1);
        for (std::int64_t i = lo; i <= hi; ++i) where_[order_[static_cast<std::size_t>(i)]] = static_cast<std::uint32_t>(i);
        work += static_cast<std::uint64_t>(hi - lo + 1);
    }

    /// Tries the moves that bring an end of the chain at p next to one of its neighbours; applies
    /// the first that shortens the travel.
    bool try_moves(std::uint32_t p, std::uint64_t& work) {
        const std::int64_t n = n_;
        const std::uint32_t c = order_[p];
        for (const std::uint32_t e : {2 * c, 2 * c + 1}) {
            for (std::size_t k = 0; k < kNeighbours; ++k) {
                const std::uint32_t f = neighbours_[e * kNeighbours + k];
                if (f == kNone) break;
                ++work;
                const bool e_exit = is_exit(e), f_exit = is_exit(f);
                const std::int64_t pe = p, pf = pos(f);
                if (e_exit == f_exit) {
                    // 2-opt: reversing the run between two exits (or two entries) links them.
                    std::int64_t a = std::min(pe, pf), b = std::max(pe, pf);
                    double delta;
                    if (e_exit) {  // links X(a)→S(a+1), X(b)→S(b+1) become X(a)→X(b), S(a+1)→S(b+1); reverse a+1…b
                        delta = link(exit_at(a), exit_at(b)) - link(exit_at(a), entry_at(a + 1));
                        if (b + 1 < n) delta += link(entry_at(a + 1), entry_at(b + 1)) - link(exit_at(b), entry_at(b + 1));
                        ++a;
                    } else {  // links X(a−1)→S(a), X(b−1)→S(b) become X(a−1)→X(b−1), S(a)→S(b); reverse a…b−1
                        delta = link(exit_at(a - 1), exit_at(b - 1)) + link(entry_at(a), entry_at(b)) -
                                link(exit_at(a - 1), entry_at(a)) - link(exit_at(b - 1), entry_at(b));
                        --b;
                    }
                    if (delta < -eps_) {
                        reverse_range(a, b, work);
                        for (const std::int64_t q : {a - 1, a, b, b + 1}) wake(q);
                        return true;
                    }
                    continue;
                }
                // Or-opt: move chain c next to f, touching it with end e (flipped if need be).
                const std::int64_t after = f_exit ? pf : (pf - 1 == pe ? pe - 1 : pf - 1);
                const std::int64_t succ = after + 1 == pe ? pe + 1 : after + 1;
                const Vec2 e_at = ends_[e], other = ends_[e ^ 1U];
                const Vec2 in = f_exit ? e_at : other, out = f_exit ? other : e_at;
                double removal = link(exit_at(pe - 1), entry_at(pe));
                if (pe + 1 < n) removal += link(exit_at(pe), entry_at(pe + 1)) - link(exit_at(pe - 1), entry_at(pe + 1));
                double insertion = link(exit_at(after), in);
                if (succ < n) insertion += link(out, entry_at(succ)) - link(exit_at(after), entry_at(succ));
                if (insertion - removal < -eps_) {
                    const std::uint32_t entry_end = f_exit ? e : (e ^ 1U);
                    flip_[c] = static_cast<std::uint8_t>(entry_end & 1U);
                    const std::array<std::uint32_t, 5> touched{c, at_or_none(pe - 1), at_or_none(pe + 1), at_or_none(after), at_or_none(succ)};
                    if (after != pe - 1) move_after(pe, after, work);
                    for (const std::uint32_t t : touched)
                        if (t != kNone) wake(where_[t]);
                    return true;
                }
            }
        }
        return false;
    }

    /// Queues the chain at position p again (its links changed); −1 and n are the path's ends.
    void wake(std::int64_t p) {
        if (p < 0 || p >= static_cast<std::int64_t>(n_)) return;
        const std::uint32_t c = order_[static_cast<std::size_t>(p)];
        if (!queued_[c]) queued_[c] = 1, queue_.push_back(c);
    }

    std::vector<Chain>& chains_;
    Vec2 start_;
    double budget_s_;
    std::vector<std::uint32_t> queue_;
    std::vector<std::uint8_t> queued_;
    double eps_ = 0.0;
    std::uint32_t n_ = 0;
    std::vector<Vec2> ends_;
    std::vector<std::uint32_t> neighbours_;
    std::vector<std::uint32_t> order_, where_;
    std::vector<std::uint8_t> flip_;
};

/// Each closed chain starts at the vertex that is cheapest between its neighbours in the sequence
/// (never dearer than where it starts now).
void reloop_in_place(std::vector<Chain>& chains, Vec2 start, double tol) {
    for (std::size_t i = 0; i < chains.size(); ++i) {
        Chain& c = chains[i];
        if (!is_closed(c, tol)) continue;
        const Vec2 before = i == 0 ? start : chains[i - 1].back();
        const bool has_next = i + 1 < chains.size();
        const Vec2 after = has_next ? chains[i + 1].front() : Vec2{};
        auto cost = [&](Vec2 v) { return distance(before, v) + (has_next ? distance(v, after) : 0.0); };
        std::size_t best = 0;
        double best_cost = cost(c.front());
        for (std::size_t v = 1; v + 1 < c.points.size(); ++v)
            if (const double k = cost(c.points[v].position); k < best_cost) best_cost = k, best = v;
        rotate_closed(c, best);
    }
}

/// Joins consecutive chains that now meet within `tol`.
void join_consecutive(std::vector<Chain>& chains, double tol) {
    std::vector<Chain> out;
    out.reserve(chains.size());
    for (Chain& c : chains)
        if (!out.empty() && distance(out.back().back(), c.front()) <= tol)
            out.back().append(std::move(c));
        else
            out.push_back(std::move(c));
    chains = std::move(out);
}

double travel(const std::vector<Chain>& chains, Vec2 start) {
    double total = 0.0;
    Vec2 at = start;
    for (const Chain& c : chains) {
        total += distance(at, c.front());
        at = c.back();
    }
    return total;
}

void check_option(double value, const char* name) {
    if (!std::isfinite(value) || value < 0.0)
        throw InputError(std::string("optimise_paths: ") + name + " must be a finite number ≥ 0, got " + std::to_string(value));
}

}  // namespace

Trace optimise_paths(const Trace& trace, const PathOptimiseOptions& o, PathOptimiseStats* stats) {
    check_option(o.merge_tolerance, "merge_tolerance");
    check_option(o.min_length, "min_length");
    check_option(o.simplify, "simplify");
    check_option(o.time_budget_s, "time_budget_s");
    if (!std::isfinite(o.start.x) || !std::isfinite(o.start.y)) throw InputError("optimise_paths: start must be finite");
    const double tol = o.merge_tolerance;

    PathOptimiseStats st;
    st.paths_in = trace.strokes.size();
    std::vector<const Points*> strokes;
    std::vector<std::uint32_t> layers;
    strokes.reserve(trace.strokes.size());
    Vec2 at = o.start;
    for (std::size_t i = 0; i < trace.strokes.size(); ++i) {
        const TraceStroke& s = trace.strokes[i];
        st.points_in += s.points.size();
        for (std::size_t k = 0; k < s.points.size(); ++k)
            if (!std::isfinite(s.points[k].position.x) || !std::isfinite(s.points[k].position.y))
                throw InputError("optimise_paths: stroke " + std::to_string(i) + ", point " + std::to_string(k) + ": coordinate is not finite");
        if (s.points.empty()) {
            ++st.filtered;
            continue;
        }
        st.travel_before += distance(at, s.points.front().position);
        at = s.points.back().position;
        strokes.push_back(&s.points);
        layers.push_back(s.layer);
    }
    if (strokes.size() >= kNone / 2) throw InputError("optimise_paths: more than 2 billion strokes");

    std::vector<std::uint32_t> kept;
    if (o.dedupe) {
        kept = drop_duplicates(strokes, tol, st.duplicates);
    } else {
        kept.resize(strokes.size());
        std::iota(kept.begin(), kept.end(), 0U);
    }

    // Three candidates, the least pen-up travel wins (ties: the earlier, which has fewer pen-downs).
    struct Candidate {
        const char* name;
        std::vector<Chain> chains;
        std::size_t filtered = 0;
        double travel = 0.0;
    };
    std::vector<Candidate> candidates;
    std::vector<Chain> adjacent = join_file_adjacent(strokes, kept, layers, tol, o.merge);
    std::vector<Chain> merged = o.merge ? merge_ends(adjacent, tol) : adjacent;
    Candidate in_file{"file order", std::move(adjacent)};
    filter_and_simplify(in_file.chains, o, in_file.filtered);
    Candidate merged_file{"merged file order", std::move(merged)};
    filter_and_simplify(merged_file.chains, o, merged_file.filtered);
    if (o.reorder && !merged_file.chains.empty()) {
        Candidate optimised{"optimised", greedy_order(merged_file.chains, o.start, o), merged_file.filtered};
        if (o.time_budget_s > 0.0) Improver(optimised.chains, o.start, o.time_budget_s).run(st.improve_moves, st.budget_exhausted);
        candidates.push_back(std::move(optimised));
    }
    if (o.merge) candidates.push_back(std::move(merged_file));
    candidates.push_back(std::move(in_file));
    for (Candidate& c : candidates) {
        if (o.reloop) reloop_in_place(c.chains, o.start, tol);
        if (o.merge) join_consecutive(c.chains, tol);
        c.travel = travel(c.chains, o.start);
    }
    const auto best = std::min_element(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
        return a.travel < b.travel || (a.travel == b.travel && a.chains.size() < b.chains.size());
    });

    Trace out = trace;
    out.strokes.clear();
    out.strokes.reserve(best->chains.size());
    for (Chain& c : best->chains) {
        st.merged += c.members - 1;
        st.reversed += c.reversed;
        st.reloops += c.rotated ? 1 : 0;
        st.points_out += c.points.size();
        out.strokes.push_back({std::move(c.points), c.layer});
    }
    st.filtered += best->filtered;
    st.paths_out = out.strokes.size();
    st.travel_after = best->travel;
    st.chosen = best->name;
    if (stats) *stats = st;
    return out;
}

}  // namespace ductus
