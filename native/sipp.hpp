// Safe-interval path planning over stopped states with lazily generated straight runs:
// the compiled twin of app/core/sipp.py driven by the A* of app/core/search.py. It reads
// only flat arrays (map, arc times, heuristic table, window table) and touches no Python
// object, so its caller may release the GIL around it.
#pragma once

#include <cstdint>
#include <vector>

#include "table.hpp"

namespace agv {

// A map's arrays and one profile's arc times (NaN: impossible), built once per both.
struct MapArrays {
    int32_t node_count = 0;
    int32_t arc_count = 0;
    std::vector<int32_t> tail, head, lane, direction;
    std::vector<double> heading;
    // Adjacency as offsets into flat lists (CSR): out_arcs, in_arcs, straight_next.
    std::vector<int32_t> out_off, out_arcs, in_off, in_arcs, straight_off, straight;
    // Arc times from a stop / at speed (s, g) to a stop / at speed at the head.
    std::vector<double> t_ss, t_sg, t_gs, t_gg;
    double rotation_time = 0.0;  // s per 90°
    // The exact heuristic's state graphs, reversed (exact.hpp), built with the arrays.
    std::vector<int32_t> time_off, time_from;  // per state: the states with a move into it
    std::vector<double> time_cost;
    std::vector<int32_t> count_off, count_from;
    std::vector<int32_t> count_cost;
    std::vector<uint8_t> stop_turns;  // per stop-and-leave move (b, c): 1 if it turns
};

// A heuristic table's arrays (HeuristicTable), borrowed for one search.
struct HeuristicView {
    const double* stop = nullptr;
    const double* passing = nullptr;
    const double* departure = nullptr;
    size_t departure_size = 0;
    const double* nodes = nullptr;
    size_t nodes_size = 0;
    const uint16_t* counts = nullptr;
    size_t counts_size = 0;
};

struct SearchRequest {
    int32_t start = 0;
    int32_t goal = 0;
    double start_time = 0.0;
    double start_heading = 0.0;  // NaN: free
    double start_latest = INF;   // how long the vehicle may stand at its start
    int32_t agv = -1;            // holder id whose own windows are not obstacles
    int64_t max_pops = 200000;
    double max_seconds = 5.0;
    int64_t tie_budget = 2000;
};

struct StepOut {
    int32_t node;
    double atime;
    double dtime;  // NaN at the goal (no end)
    bool tnode;
    double heading_in;   // NaN: none
    double heading_out;  // NaN: none
    int32_t arc_in;      // -1 at the start
};

enum class SearchStatus { found = 0, no_path = 1, budget = 2 };

struct SearchResult {
    SearchStatus status = SearchStatus::no_path;
    std::vector<StepOut> steps;
    int64_t popped = 0;
    int64_t expanded = 0;  // stopped states only (run cursors apart), as BudgetedCounter
    int64_t generated = 0;
    int64_t reopened = 0;
};

SearchResult plan_sipp(const MapArrays& map, const WindowTable& table,
                       const HeuristicView& h, const SearchRequest& request);

double turn_angle(double from, double to);

}  // namespace agv
