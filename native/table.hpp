// The reservation table's windows as flat sorted arrays, per node and per lane, kept in
// step with app/core/reservations.py's ReservationTable (which calls add/remove on every
// change), so that a search reads them in place instead of rebuilding Python objects.
#pragma once

#include <cstdint>
#include <shared_mutex>
#include <vector>

#include "intervals.hpp"

namespace agv {

// A node window as the planner sees it: held from lo to hi (ReservationTable's w.lo/w.hi).
struct NodeWindow {
    double lo;
    double hi;
    int32_t holder;
};

struct LaneWindow {
    double start;  // departure from the arc's tail
    double end;    // arrival at its head
    int32_t direction;
    int32_t holder;
};

// Presence intervals of one node: a vehicle may be there at any time inside one.
struct SafeIntervals {
    std::vector<double> los;
    std::vector<double> his;

    // Index of the interval that holds time t, or -1.
    int find(double t) const {
        auto it = std::upper_bound(los.begin(), los.end(), t + TIME_EPS);
        int i = static_cast<int>(it - los.begin()) - 1;
        if (i >= 0 && t <= his[static_cast<size_t>(i)] + TIME_EPS) return i;
        return -1;
    }
    bool free() const { return los.size() == 1 && los[0] == -INF && his[0] == INF; }
    void clear() {
        los.clear();
        his.clear();
    }
};

class WindowTable {
public:
    explicit WindowTable(double clearance) : clearance_(clearance) {}

    void add_node(int32_t node, double lo, double hi, int32_t holder);
    // Removes one window with exactly these values; false if there is none.
    bool remove_node(int32_t node, double lo, double hi, int32_t holder);
    void add_lane(int32_t lane, double start, double end, int32_t direction, int32_t holder);
    bool remove_lane(int32_t lane, double start, double end, int32_t direction,
                     int32_t holder);
    void clear();

    double clearance() const { return clearance_; }

    // Searches read the arrays under a shared lock, changes take it exclusively (the
    // bindings do both, with the GIL released while they wait): a search planning outside
    // the fleet's lock never sees a change half made.
    std::shared_mutex& mutex() const { return mutex_; }
    size_t node_window_count() const;
    size_t lane_window_count() const;

    // reservations._gaps over the windows of holders other than `exclude`.
    void safe_intervals(int32_t node, int32_t exclude, SafeIntervals& out) const;

    bool has_lane_windows(int32_t lane) const {
        return lane >= 0 && static_cast<size_t>(lane) < lanes_.size() &&
               !lanes_[static_cast<size_t>(lane)].empty();
    }

    // Calls f(window) for each lane window of another holder that ends after `start` and
    // starts no later than `starting_by` (ReservationTable.lane_windows_from).
    template <class F>
    void lane_windows_from(int32_t lane, double start, int32_t exclude, double starting_by,
                           F&& f) const {
        if (!has_lane_windows(lane)) return;
        const auto& bucket = lanes_[static_cast<size_t>(lane)];
        // No window is longer than the lane's longest: none starting before this ends late.
        double earliest = start - longest_[static_cast<size_t>(lane)] - TIME_EPS;
        auto it = std::lower_bound(
            bucket.begin(), bucket.end(), earliest,
            [](const LaneWindow& w, double t) { return w.start < t; });
        for (; it != bucket.end() && it->start <= starting_by; ++it) {
            if (it->holder != exclude && it->end > start - TIME_EPS) f(*it);
        }
    }

    // validation.conflicting's twin: the first of a route's windows that meets a window
    // of a holder other than `exclude` by §4's rules (conflicts.py: node overlap; head-on
    // and overtaking on a lane), as its index — the node windows 0 … n_nodes − 1, the lane
    // windows after them —, or -1 if none does.
    int64_t first_conflict(const int32_t* nodes, const double* starts, const double* ends,
                           size_t n_nodes, const int32_t* lanes, const double* lane_starts,
                           const double* lane_ends, const int32_t* directions,
                           size_t n_lanes, int32_t exclude) const;

private:
    mutable std::shared_mutex mutex_;
    double clearance_;
    std::vector<std::vector<NodeWindow>> nodes_;  // each sorted by (lo, hi, holder)
    std::vector<std::vector<LaneWindow>> lanes_;  // each sorted by start
    std::vector<double> longest_;                 // per lane: the longest window added
};

}  // namespace agv
