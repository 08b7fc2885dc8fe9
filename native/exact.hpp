// The exact (turn-aware) heuristic of planning-model.md §3: a backward Dijkstra from the
// target over (arc, motion) states, the compiled twin of app/core/heuristics.py's
// _ExactGraph (its docstring defines the states P_b, Q_b, Z_b and the count graph R_b).
#pragma once

#include <cstdint>
#include <vector>

#include "sipp.hpp"

namespace agv {

// Fills the reversed state graphs of `map` (its arc times and rotation time set).
void build_exact_graphs(MapArrays& map);

struct ExactTables {
    std::vector<double> stop, passing, departure;  // per arc
    std::vector<uint16_t> counts;                  // per P, Q, Z state (3 per arc)
};

ExactTables exact_tables(const MapArrays& map, int32_t target);

}  // namespace agv
