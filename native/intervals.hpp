// Sets of allowed departure times as sorted vectors of disjoint closed spans: the C++
// twin of app/core/intervals.py, kept line for line so both engines agree to the bit.
#pragma once

#include <algorithm>
#include <cmath>
#include <initializer_list>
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

// A sorted set of spans with room for a few in place. Most sets of departures a search
// builds hold one or two spans; as std::vector each was a heap allocation, and malloc and
// free were a fifth of a warm search's time (perf, 1,000 AGVs on the 39k-cell map).
class Spans {
public:
    Spans() = default;
    Spans(std::initializer_list<Span> init) { assign(init.begin(), init.end()); }
    explicit Spans(size_t n) { resize(n); }
    Spans(const Spans& o) { assign(o.begin(), o.end()); }
    Spans(Spans&& o) noexcept { take(o); }
    Spans& operator=(const Spans& o) {
        if (this != &o) assign(o.begin(), o.end());
        return *this;
    }
    Spans& operator=(Spans&& o) noexcept {
        if (this != &o) {
            release();
            take(o);
        }
        return *this;
    }
    ~Spans() { release(); }

    size_t size() const { return size_; }
    bool empty() const { return size_ == 0; }
    Span* data() { return data_; }
    const Span* data() const { return data_; }
    Span* begin() { return data_; }
    Span* end() { return data_ + size_; }
    const Span* begin() const { return data_; }
    const Span* end() const { return data_ + size_; }
    Span& operator[](size_t i) { return data_[i]; }
    const Span& operator[](size_t i) const { return data_[i]; }
    Span& front() { return data_[0]; }
    Span& back() { return data_[size_ - 1]; }
    const Span& front() const { return data_[0]; }
    const Span& back() const { return data_[size_ - 1]; }

    void clear() { size_ = 0; }
    void reserve(size_t n) {
        if (n > cap_) grow(n);
    }
    void resize(size_t n) {
        reserve(n);
        for (size_t i = size_; i < n; ++i) data_[i] = Span{0.0, 0.0};
        size_ = n;
    }
    void push_back(const Span& s) {
        if (size_ == cap_) grow(2 * cap_);
        data_[size_++] = s;
    }
    void assign(const Span* first, const Span* last) {
        const auto n = static_cast<size_t>(last - first);
        clear();
        reserve(n);
        std::copy(first, last, data_);
        size_ = n;
    }
    void swap(Spans& o) noexcept {
        Spans t(std::move(o));
        o = std::move(*this);
        *this = std::move(t);
    }
    bool operator==(const Spans& o) const {
        return size_ == o.size_ && std::equal(begin(), end(), o.begin());
    }

private:
    static constexpr size_t INLINE = 4;
    Span inline_[INLINE];
    Span* data_ = inline_;
    size_t size_ = 0;
    size_t cap_ = INLINE;

    void grow(size_t n) {
        Span* bigger = new Span[n];
        std::copy(data_, data_ + size_, bigger);
        release();
        data_ = bigger;
        cap_ = n;
    }
    void release() {
        if (data_ != inline_) delete[] data_;
        data_ = inline_;
        cap_ = INLINE;
    }
    void take(Spans& o) {  // this is empty, in place
        if (o.data_ == o.inline_) {
            std::copy(o.data_, o.data_ + o.size_, inline_);
            data_ = inline_;
            cap_ = INLINE;
        } else {
            data_ = o.data_;
            cap_ = o.cap_;
            o.data_ = o.inline_;
            o.cap_ = INLINE;
        }
        size_ = o.size_;
        o.size_ = 0;
    }
};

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
