// Sets of allowed departure times as sorted vectors of disjoint closed spans: the C++
// twin of app/core/intervals.py, kept line for line so both engines agree to the bit.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <vector>

namespace agv {

constexpr double INF = std::numeric_limits<double>::infinity();
constexpr double TIME_EPS = 1e-6;  // §4's tolerance of every time comparison
constexpr double SLACK = 1e-9;     // float noise: a span this much "inverted" is an instant

struct Span {
    double lo;
    double hi;
    bool operator==(const Span& o) const { return lo == o.lo && hi == o.hi; }
    bool operator<(const Span& o) const { return lo < o.lo || (lo == o.lo && hi < o.hi); }
};
using Spans = std::vector<Span>;

// The intervals [los[i] - offset, his[i] - offset] that meet [lo, hi].
inline void shifted(const std::vector<double>& los, const std::vector<double>& his,
                    double offset, double lo, double hi, Spans& out) {
    out.clear();
    auto first = std::lower_bound(his.begin(), his.end(), lo + offset - SLACK);
    for (size_t i = static_cast<size_t>(first - his.begin()); i < los.size(); ++i) {
        double a = los[i] - offset;
        if (a > hi + SLACK) break;
        out.push_back({a, his[i] - offset});
    }
}

inline Spans intersect(const Span* a, size_t na, const Spans& b) {
    Spans out;
    size_t i = 0, j = 0;
    while (i < na && j < b.size()) {
        double lo = a[i].lo > b[j].lo ? a[i].lo : b[j].lo;
        double hi = a[i].hi < b[j].hi ? a[i].hi : b[j].hi;
        if (hi >= lo - SLACK) out.push_back({lo, hi > lo ? hi : lo});
        if (a[i].hi < b[j].hi) ++i; else ++j;
    }
    return out;
}

inline Spans intersect(const Spans& a, const Spans& b) { return intersect(a.data(), a.size(), b); }

// a minus the union of open intervals (endpoints stay allowed: touching is fine).
// `forbidden` is sorted in place.
inline Spans subtract_open(const Spans& a, Spans& forbidden) {
    if (forbidden.empty()) return a;
    std::sort(forbidden.begin(), forbidden.end());
    Spans out;
    for (const Span& s : a) {
        double cur = s.lo;
        for (const Span& f : forbidden) {
            if (f.hi <= cur || f.lo >= s.hi) continue;
            if (f.lo > cur) out.push_back({cur, f.lo});
            cur = std::max(cur, f.hi);
            if (cur > s.hi) break;
        }
        if (cur <= s.hi) out.push_back({cur, s.hi});
    }
    return out;
}

// The union of two sorted sets, merged into disjoint spans.
inline Spans unite(const Spans& a, const Spans& b) {
    if (a.empty()) return b;
    if (b.empty()) return a;
    Spans merged(a.size() + b.size());
    std::merge(a.begin(), a.end(), b.begin(), b.end(), merged.begin());
    Spans out;
    for (const Span& s : merged) {
        if (!out.empty() && s.lo <= out.back().hi + SLACK) {
            if (s.hi > out.back().hi) out.back().hi = s.hi;
        } else {
            out.push_back(s);
        }
    }
    return out;
}

// The part of `a` outside `covered` into `out`; a piece cut down to eps or less is dropped.
// Returns whether anything was cut (out differs from a).
inline bool subtract_covered(const Spans& a, const Spans& covered, double eps, Spans& out) {
    out.clear();
    if (covered.empty()) {
        out = a;
        return false;
    }
    size_t j = 0;
    for (const Span& s : a) {
        while (j < covered.size() && covered[j].hi + eps < s.lo) ++j;
        double cur = s.lo;
        bool cut = false;
        for (size_t k = j; k < covered.size() && covered[k].lo - eps <= s.hi; ++k) {
            if (covered[k].lo - cur > eps) out.push_back({cur, covered[k].lo});
            cur = std::max(cur, covered[k].hi);
            cut = true;
            if (cur >= s.hi) break;
        }
        if (cur <= s.hi && (!cut || s.hi - cur > eps)) out.push_back({cur, s.hi});
    }
    return !(out == a);
}

// Departures t for which running a lane over [t+enter, t+leave] conflicts with another
// vehicle's window [w_start, w_end] on it: head-on if opposite, overtaking if the same way.
inline std::optional<Span> lane_forbidden(double w_start, double w_end, bool same_direction,
                                          double enter, double leave) {
    double lo, hi;
    if (!same_direction) {
        lo = w_start - leave;
        hi = w_end - enter;
    } else if (leave - enter < w_end - w_start) {
        lo = w_start - enter;  // we would pass it
        hi = w_end - leave;
    } else {
        lo = w_end - leave;  // it would pass us
        hi = w_start - enter;
    }
    if (hi > lo && !std::isnan(hi - lo)) return Span{lo, hi};
    return std::nullopt;
}

}  // namespace agv
