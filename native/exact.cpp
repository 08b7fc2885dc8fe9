#include "exact.hpp"

#include <cmath>
#include <utility>

namespace agv {

namespace {

constexpr uint16_t COUNT_UNREACHABLE = 65535;  // heuristics.COUNT_UNREACHABLE

struct Edge {
    int32_t from;
    int32_t to;
};

// Reversed CSR of forward edges: for each state, the states with a move into it.
template <class W>
void reverse_csr(int32_t size, const std::vector<Edge>& edges, const std::vector<W>& costs,
                 std::vector<int32_t>& off, std::vector<int32_t>& from, std::vector<W>& cost) {
    off.assign(static_cast<size_t>(size) + 1, 0);
    for (const Edge& e : edges) ++off[static_cast<size_t>(e.to) + 1];
    for (size_t i = 1; i < off.size(); ++i) off[i] += off[i - 1];
    from.resize(edges.size());
    cost.resize(edges.size());
    std::vector<int32_t> fill(off.begin(), off.end() - 1);
    for (size_t k = 0; k < edges.size(); ++k) {
        const auto at = static_cast<size_t>(fill[static_cast<size_t>(edges[k].to)]++);
        from[at] = edges[k].from;
        cost[at] = costs[k];
    }
}

// An indexed 4-ary min-heap of states by distance, with decrease-key: each state is in it
// at most once (a lazy heap of pairs holds every improvement and was most of the time).
class StateHeap {
public:
    explicit StateHeap(size_t size) : pos_(size, -1) {}
    bool empty() const { return items_.empty(); }

    void push_or_decrease(int32_t v, double d) {
        int32_t& at = pos_[static_cast<size_t>(v)];
        if (at < 0) {
            at = static_cast<int32_t>(items_.size());
            items_.push_back({d, v});
        } else {
            items_[static_cast<size_t>(at)].first = d;
        }
        up(static_cast<size_t>(at));
    }

    std::pair<double, int32_t> pop() {
        const auto top = items_.front();
        pos_[static_cast<size_t>(top.second)] = -2;  // settled
        items_.front() = items_.back();
        items_.pop_back();
        if (!items_.empty()) {
            pos_[static_cast<size_t>(items_.front().second)] = 0;
            down(0);
        }
        return top;
    }

    bool settled(int32_t v) const { return pos_[static_cast<size_t>(v)] == -2; }

private:
    std::vector<std::pair<double, int32_t>> items_;
    std::vector<int32_t> pos_;  // index in items_, -1 never pushed, -2 popped

    void place(size_t i, std::pair<double, int32_t> item) {
        items_[i] = item;
        pos_[static_cast<size_t>(item.second)] = static_cast<int32_t>(i);
    }
    void up(size_t i) {
        const auto item = items_[i];
        while (i > 0) {
            const size_t parent = (i - 1) / 4;
            if (!(item.first < items_[parent].first)) break;
            place(i, items_[parent]);
            i = parent;
        }
        place(i, item);
    }
    void down(size_t i) {
        const auto item = items_[i];
        const size_t n = items_.size();
        for (;;) {
            const size_t first = 4 * i + 1;
            if (first >= n) break;
            size_t best = first;
            const size_t last = std::min(first + 4, n);
            for (size_t c = first + 1; c < last; ++c) {
                if (items_[c].first < items_[best].first) best = c;
            }
            if (!(items_[best].first < item.first)) break;
            place(i, items_[best]);
            i = best;
        }
        place(i, item);
    }
};

template <class W>
std::vector<double> dijkstra(const std::vector<int32_t>& off, const std::vector<int32_t>& from,
                             const std::vector<W>& cost, const std::vector<int32_t>& sources) {
    const size_t size = off.size() - 1;
    std::vector<double> dist(size, INF);
    StateHeap heap(size);
    for (int32_t s : sources) {
        dist[static_cast<size_t>(s)] = 0.0;
        heap.push_or_decrease(s, 0.0);
    }
    while (!heap.empty()) {
        const auto [d, u] = heap.pop();
        for (int32_t p = off[static_cast<size_t>(u)]; p < off[static_cast<size_t>(u) + 1]; ++p) {
            const auto v = from[static_cast<size_t>(p)];
            const double nd = d + static_cast<double>(cost[static_cast<size_t>(p)]);
            if (nd < dist[static_cast<size_t>(v)] && !heap.settled(v)) {
                dist[static_cast<size_t>(v)] = nd;
                heap.push_or_decrease(v, nd);
            }
        }
    }
    return dist;
}

bool straight_on(const MapArrays& m, int32_t b, int32_t c) {
    for (int32_t p = m.straight_off[static_cast<size_t>(b)];
         p < m.straight_off[static_cast<size_t>(b) + 1]; ++p) {
        if (m.straight[static_cast<size_t>(p)] == c) return true;
    }
    return false;
}

}  // namespace

void build_exact_graphs(MapArrays& m) {
    const int32_t n = m.arc_count;
    m.stop_turns.clear();
    std::vector<Edge> edges, count_edges;
    std::vector<double> costs;
    std::vector<int32_t> count_costs;
    auto edge = [&](int32_t a, int32_t b, double t) {
        if (!std::isnan(t)) {
            edges.push_back({a, b});
            costs.push_back(t);
        }
    };
    for (int32_t b = 0; b < n; ++b) {
        const auto i = static_cast<size_t>(b);
        edge(b, 2 * n + b, m.t_ss[i]);      // P_b → Z_b
        edge(n + b, 2 * n + b, m.t_gs[i]);  // Q_b → Z_b
        for (int32_t p = m.straight_off[i]; p < m.straight_off[i + 1]; ++p) {
            const int32_t c = m.straight[static_cast<size_t>(p)];
            edge(b, n + c, m.t_sg[i]);      // P_b → Q_c
            edge(n + b, n + c, m.t_gg[i]);  // Q_b → Q_c
            count_edges.push_back({b, c});
            count_costs.push_back(0);
        }
        const int32_t head = m.head[i];
        for (int32_t p = m.out_off[static_cast<size_t>(head)];
             p < m.out_off[static_cast<size_t>(head) + 1]; ++p) {
            const int32_t c = m.out_arcs[static_cast<size_t>(p)];
            const double angle = turn_angle(m.heading[i], m.heading[static_cast<size_t>(c)]);
            edge(2 * n + b, c, m.rotation_time * angle / 90.0);  // Z_b → P_c
            m.stop_turns.push_back(angle > 0 ? 1 : 0);
            if (!straight_on(m, b, c)) {  // straight on, running beats stopping
                count_edges.push_back({b, c});
                count_costs.push_back(1 + (angle > 0 ? 1 : 0));
            }
        }
    }
    reverse_csr(3 * n, edges, costs, m.time_off, m.time_from, m.time_cost);
    reverse_csr(n, count_edges, count_costs, m.count_off, m.count_from, m.count_cost);
}

ExactTables exact_tables(const MapArrays& m, int32_t target) {
    const int32_t n = m.arc_count;
    const auto arcs = static_cast<size_t>(n);
    std::vector<int32_t> into;  // the arcs into the target
    for (int32_t p = m.in_off[static_cast<size_t>(target)];
         p < m.in_off[static_cast<size_t>(target) + 1]; ++p) {
        into.push_back(m.in_arcs[static_cast<size_t>(p)]);
    }
    std::vector<int32_t> stopped_there;
    for (int32_t a : into) stopped_there.push_back(2 * n + a);
    const std::vector<double> dist = dijkstra(m.time_off, m.time_from, m.time_cost,
                                              stopped_there);
    ExactTables t;
    t.departure.assign(dist.begin(), dist.begin() + n);
    t.stop.assign(dist.begin() + 2 * n, dist.end());
    t.passing.assign(arcs, INF);
    for (size_t a = 0; a < arcs; ++a) {
        if (m.head[a] == target) t.stop[a] = 0.0;
        // Running through head(a) straight on: continue on some c, moving at tail(c).
        for (int32_t p = m.straight_off[a]; p < m.straight_off[a + 1]; ++p) {
            const double moving = dist[arcs + static_cast<size_t>(m.straight[static_cast<size_t>(p)])];
            if (moving < t.passing[a]) t.passing[a] = moving;
        }
    }
    // Fewest stops and turns: R_b per run, then Z_b the best stop-and-leave move.
    const std::vector<double> runs = dijkstra(m.count_off, m.count_from, m.count_cost, into);
    std::vector<double> stopped(arcs, INF);
    size_t move = 0;  // index of (b, c) in stop_turns: arcs in order, then out_arcs(head b)
    for (size_t b = 0; b < arcs; ++b) {
        const int32_t head = m.head[b];
        for (int32_t p = m.out_off[static_cast<size_t>(head)];
             p < m.out_off[static_cast<size_t>(head) + 1]; ++p, ++move) {
            const auto c = static_cast<size_t>(m.out_arcs[static_cast<size_t>(p)]);
            const double v = 1.0 + m.stop_turns[move] + runs[c];
            if (v < stopped[b]) stopped[b] = v;
        }
        if (head == target) stopped[b] = 0.0;
    }
    auto clip = [](double v) {
        return std::isfinite(v) ? static_cast<uint16_t>(std::min(v, 65535.0)) : COUNT_UNREACHABLE;
    };
    t.counts.reserve(3 * arcs);
    for (int part = 0; part < 2; ++part)
        for (double v : runs) t.counts.push_back(clip(v));
    for (double v : stopped) t.counts.push_back(clip(v));
    return t;
}

}  // namespace agv
