#include "table.hpp"

#include <tuple>

namespace agv {

namespace {

bool node_before(const NodeWindow& a, const NodeWindow& b) {
    return std::tie(a.lo, a.hi, a.holder) < std::tie(b.lo, b.hi, b.holder);
}

template <class T>
std::vector<T>& bucket_at(std::vector<std::vector<T>>& buckets, int32_t index) {
    if (static_cast<size_t>(index) >= buckets.size()) {
        buckets.resize(static_cast<size_t>(index) + 1);
    }
    return buckets[static_cast<size_t>(index)];
}

// conflicts.overlaps: open intervals, with the tolerance.
bool overlaps(double s1, double e1, double s2, double e2) {
    return s1 < e2 - TIME_EPS && s2 < e1 - TIME_EPS;
}

// conflicts.lane_conflict (head-on or overtaking) as a yes or no.
bool lane_conflict(double start, double end, int32_t direction, double other_start,
                   double other_end, int32_t other_direction) {
    if (direction != other_direction) return overlaps(start, end, other_start, other_end);
    return (start < other_start - TIME_EPS && end > other_end + TIME_EPS) ||
           (other_start < start - TIME_EPS && other_end > end + TIME_EPS);
}

}  // namespace

int64_t WindowTable::first_conflict(const int32_t* nodes, const double* starts,
                                    const double* ends, size_t n_nodes, const int32_t* lanes,
                                    const double* lane_starts, const double* lane_ends,
                                    const int32_t* directions, size_t n_lanes,
                                    int32_t exclude) const {
    for (size_t i = 0; i < n_nodes; ++i) {
        const int32_t node = nodes[i];
        if (node < 0 || static_cast<size_t>(node) >= nodes_.size()) continue;
        // Sorted by lo: once one starts at the end or later, none after it overlaps.
        for (const NodeWindow& w : nodes_[static_cast<size_t>(node)]) {
            if (!(w.lo < ends[i] - TIME_EPS)) break;
            if (w.holder != exclude && overlaps(w.lo, w.hi, starts[i], ends[i])) {
                return static_cast<int64_t>(i);
            }
        }
    }
    for (size_t j = 0; j < n_lanes; ++j) {
        bool meets = false;
        // ReservationTable.lane_blockers: those that may touch [start, end].
        lane_windows_from(lanes[j], lane_starts[j], exclude, lane_ends[j] + TIME_EPS,
                          [&](const LaneWindow& w) {
            meets = meets || lane_conflict(lane_starts[j], lane_ends[j], directions[j],
                                           w.start, w.end, w.direction);
        });
        if (meets) return static_cast<int64_t>(n_nodes + j);
    }
    return -1;
}

void WindowTable::add_node(int32_t node, double lo, double hi, int32_t holder) {
    auto& bucket = bucket_at(nodes_, node);
    NodeWindow w{lo, hi, holder};
    bucket.insert(std::upper_bound(bucket.begin(), bucket.end(), w, node_before), w);
}

bool WindowTable::remove_node(int32_t node, double lo, double hi, int32_t holder) {
    if (node < 0 || static_cast<size_t>(node) >= nodes_.size()) return false;
    auto& bucket = nodes_[static_cast<size_t>(node)];
    NodeWindow w{lo, hi, holder};
    auto it = std::lower_bound(bucket.begin(), bucket.end(), w, node_before);
    if (it == bucket.end() || node_before(w, *it)) return false;
    bucket.erase(it);
    return true;
}

void WindowTable::add_lane(int32_t lane, double start, double end, int32_t direction,
                           int32_t holder) {
    auto& bucket = bucket_at(lanes_, lane);
    if (longest_.size() < lanes_.size()) longest_.resize(lanes_.size(), 0.0);
    auto& longest = longest_[static_cast<size_t>(lane)];
    if (bucket.empty()) longest = 0.0;
    longest = std::max(longest, end - start);
    LaneWindow w{start, end, direction, holder};
    auto it = std::upper_bound(bucket.begin(), bucket.end(), start,
                               [](double t, const LaneWindow& x) { return t < x.start; });
    bucket.insert(it, w);
}

bool WindowTable::remove_lane(int32_t lane, double start, double end, int32_t direction,
                              int32_t holder) {
    if (lane < 0 || static_cast<size_t>(lane) >= lanes_.size()) return false;
    auto& bucket = lanes_[static_cast<size_t>(lane)];
    auto it = std::lower_bound(bucket.begin(), bucket.end(), start,
                               [](const LaneWindow& x, double t) { return x.start < t; });
    for (; it != bucket.end() && it->start == start; ++it) {
        if (it->end == end && it->direction == direction && it->holder == holder) {
            bucket.erase(it);
            return true;
        }
    }
    return false;
}

void WindowTable::clear() {
    nodes_.clear();
    lanes_.clear();
    longest_.clear();
}

size_t WindowTable::node_window_count() const {
    size_t n = 0;
    for (const auto& b : nodes_) n += b.size();
    return n;
}

size_t WindowTable::lane_window_count() const {
    size_t n = 0;
    for (const auto& b : lanes_) n += b.size();
    return n;
}

void WindowTable::safe_intervals(int32_t node, int32_t exclude, SafeIntervals& out) const {
    out.los.clear();
    out.his.clear();
    const double c = clearance_;
    double cur_end = -INF;
    bool any = false;
    if (node >= 0 && static_cast<size_t>(node) < nodes_.size()) {
        // Windows come sorted by (lo, hi): the order reservations._gaps sorts them in.
        for (const NodeWindow& w : nodes_[static_cast<size_t>(node)]) {
            if (w.holder == exclude) continue;
            any = true;
            const double s = w.lo, e = w.hi;
            if (s >= cur_end) {
                // A gap [cur_end, s] of the union; for presence the clearance is shaved off.
                const double lo = cur_end == -INF ? -INF : cur_end + c;
                const double hi = s - c;
                if (lo - TIME_EPS <= hi + TIME_EPS && !(cur_end == -INF && s == -INF)) {
                    out.los.push_back(lo);
                    out.his.push_back(hi);
                }
                cur_end = e;
            } else {
                cur_end = std::max(cur_end, e);
            }
        }
    }
    if (!any) {
        out.los.assign(1, -INF);
        out.his.assign(1, INF);
        return;
    }
    if (cur_end < INF) {
        out.los.push_back(cur_end + c);
        out.his.push_back(INF);
    }
}

}  // namespace agv
