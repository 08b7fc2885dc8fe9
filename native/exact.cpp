#include "exact.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <future>
#include <utility>

namespace agv {

namespace {

constexpr uint16_t COUNT_UNREACHABLE = 65535;  // heuristics.COUNT_UNREACHABLE
constexpr int32_t PARALLEL_COUNTS_FROM = 20000;  // arcs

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

// A monotone priority queue of (distance, state) — a radix heap. Dijkstra pops distances
// in non-decreasing order, and non-negative IEEE doubles sort as their bit patterns do, so
// an entry goes into the bucket of the highest bit where its key differs from the last key
// popped; a pop that finds bucket 0 empty moves only the lowest non-empty bucket down.
// Entries are lazy (an improvement is a new entry; the stale one is skipped when popped).
// With the count graph's buckets below it took a table of the 39k-cell scale map from
// 54 ms (an indexed 4-ary heap for both) to 17 ms, the same values to the bit.
class RadixHeap {
public:
    bool empty() const { return size_ == 0; }

    void push(double d, int32_t v) {
        const uint64_t key = bits(d);
        buckets_[bucket(key)].push_back({key, v});
        ++size_;
    }

    std::pair<double, int32_t> pop() {
        if (buckets_[0].empty()) {
            size_t i = 1;
            while (buckets_[i].empty()) ++i;
            uint64_t least = buckets_[i].front().first;
            for (const auto& e : buckets_[i]) least = std::min(least, e.first);
            last_ = least;
            for (const auto& e : buckets_[i]) buckets_[bucket(e.first)].push_back(e);
            buckets_[i].clear();
        }
        const auto e = buckets_[0].back();
        buckets_[0].pop_back();
        --size_;
        double d;
        std::memcpy(&d, &e.first, sizeof d);
        return {d, e.second};
    }

private:
    std::array<std::vector<std::pair<uint64_t, int32_t>>, 65> buckets_;
    uint64_t last_ = 0;
    size_t size_ = 0;

    static uint64_t bits(double d) {
        uint64_t key;
        std::memcpy(&key, &d, sizeof key);
        return key;
    }
    size_t bucket(uint64_t key) const {
        return key == last_ ? 0 : static_cast<size_t>(64 - __builtin_clzll(key ^ last_));
    }
};

// Shortest distances to the sources over the reversed graph (off, from, cost).
template <class W>
std::vector<double> dijkstra(const std::vector<int32_t>& off, const std::vector<int32_t>& from,
                             const std::vector<W>& cost, const std::vector<int32_t>& sources) {
    const size_t size = off.size() - 1;
    std::vector<double> dist(size, INF);
    RadixHeap heap;
    for (int32_t s : sources) {
        dist[static_cast<size_t>(s)] = 0.0;
        heap.push(0.0, s);
    }
    while (!heap.empty()) {
        const auto [d, u] = heap.pop();
        if (d > dist[static_cast<size_t>(u)]) continue;  // stale: improved since
        for (int32_t p = off[static_cast<size_t>(u)]; p < off[static_cast<size_t>(u) + 1]; ++p) {
            const auto v = static_cast<size_t>(from[static_cast<size_t>(p)]);
            const double nd = d + static_cast<double>(cost[static_cast<size_t>(p)]);
            if (nd < dist[v]) {
                dist[v] = nd;
                heap.push(nd, static_cast<int32_t>(v));
            }
        }
    }
    return dist;
}

// The same for small non-negative integer costs (the count graph: 0, 1, 2): a bucket per
// distance, each drained in turn, O(states + moves).
std::vector<double> bucket_dijkstra(const std::vector<int32_t>& off,
                                    const std::vector<int32_t>& from,
                                    const std::vector<int32_t>& cost,
                                    const std::vector<int32_t>& sources) {
    const size_t size = off.size() - 1;
    std::vector<int64_t> dist(size, -1);  // -1: not reached
    std::vector<std::vector<int32_t>> level(1);
    for (int32_t s : sources) {
        dist[static_cast<size_t>(s)] = 0;
        level[0].push_back(s);
    }
    for (size_t d = 0; d < level.size(); ++d) {
        for (size_t i = 0; i < level[d].size(); ++i) {  // 0-cost moves append to this level
            const auto u = static_cast<size_t>(level[d][i]);
            if (dist[u] != static_cast<int64_t>(d)) continue;  // stale
            for (int32_t p = off[u]; p < off[u + 1]; ++p) {
                const auto v = static_cast<size_t>(from[static_cast<size_t>(p)]);
                const auto nd = static_cast<int64_t>(d) + cost[static_cast<size_t>(p)];
                if (dist[v] < 0 || nd < dist[v]) {
                    dist[v] = nd;
                    if (level.size() <= static_cast<size_t>(nd)) level.resize(static_cast<size_t>(nd) + 1);
                    level[static_cast<size_t>(nd)].push_back(static_cast<int32_t>(v));
                }
            }
        }
        std::vector<int32_t>().swap(level[d]);
    }
    std::vector<double> out(size, INF);
    for (size_t i = 0; i < size; ++i) {
        if (dist[i] >= 0) out[i] = static_cast<double>(dist[i]);
    }
    return out;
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
    // Fewest stops and turns (R_b per run) in a second thread on large maps, beside the
    // time graph's Dijkstra: it is a fifth of a table's time on the 39k-cell map (21 → 17
    // ms with it left out), and a thread costs more than a small map's whole table.
    auto count_runs = [&] { return bucket_dijkstra(m.count_off, m.count_from, m.count_cost, into); };
    std::future<std::vector<double>> counted;
    if (n >= PARALLEL_COUNTS_FROM) counted = std::async(std::launch::async, count_runs);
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
    // Z_b: the best stop-and-leave move after R_b.
    const std::vector<double> runs = counted.valid() ? counted.get() : count_runs();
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
