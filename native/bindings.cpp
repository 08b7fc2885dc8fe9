// The Python face of the engine (module app.core._engine): a window table the reservation
// table keeps in step, a map's arrays, and `search`, which runs the SIPP search with the GIL
// released. app/core/native_search.py is the only caller; app/core/_engine.pyi types it.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstring>
#include <mutex>
#include <shared_mutex>
#include <string>

#include "exact.hpp"
#include "sipp.hpp"

namespace py = pybind11;
using namespace agv;

namespace {

template <class T>
std::vector<T> to_vector(const py::array_t<T, py::array::c_style | py::array::forcecast>& a) {
    return std::vector<T>(a.data(), a.data() + a.size());
}

// A borrowed view of a buffer of T (array.array or numpy), checked for its item size.
template <class T>
std::pair<const T*, size_t> view(const py::buffer& b, const char* what) {
    py::buffer_info info = b.request();
    if (info.ndim != 1 || (info.size > 0 && info.itemsize != static_cast<py::ssize_t>(sizeof(T)))) {
        throw py::value_error(std::string(what) + ": expected a flat buffer of " +
                              std::to_string(sizeof(T)) + "-byte items");
    }
    return {static_cast<const T*>(info.ptr), static_cast<size_t>(info.size)};
}

MapArrays make_map(py::array_t<int32_t> tail, py::array_t<int32_t> head,
                   py::array_t<int32_t> lane, py::array_t<int32_t> direction,
                   py::array_t<double> heading, py::array_t<int32_t> out_off,
                   py::array_t<int32_t> out_arcs, py::array_t<int32_t> in_off,
                   py::array_t<int32_t> in_arcs, py::array_t<int32_t> straight_off,
                   py::array_t<int32_t> straight, py::array_t<double> t_ss,
                   py::array_t<double> t_sg, py::array_t<double> t_gs,
                   py::array_t<double> t_gg, double rotation_time) {
    MapArrays m;
    m.tail = to_vector<int32_t>(tail);
    m.head = to_vector<int32_t>(head);
    m.lane = to_vector<int32_t>(lane);
    m.direction = to_vector<int32_t>(direction);
    m.heading = to_vector<double>(heading);
    m.out_off = to_vector<int32_t>(out_off);
    m.out_arcs = to_vector<int32_t>(out_arcs);
    m.in_off = to_vector<int32_t>(in_off);
    m.in_arcs = to_vector<int32_t>(in_arcs);
    m.straight_off = to_vector<int32_t>(straight_off);
    m.straight = to_vector<int32_t>(straight);
    m.t_ss = to_vector<double>(t_ss);
    m.t_sg = to_vector<double>(t_sg);
    m.t_gs = to_vector<double>(t_gs);
    m.t_gg = to_vector<double>(t_gg);
    m.rotation_time = rotation_time;
    m.arc_count = static_cast<int32_t>(m.tail.size());
    m.node_count = static_cast<int32_t>(m.out_off.size()) - 1;
    const size_t arcs = m.tail.size();
    for (const auto* v : {&m.head, &m.lane, &m.direction}) {
        if (v->size() != arcs) throw py::value_error("arc arrays differ in length");
    }
    for (const auto* v : {&m.heading, &m.t_ss, &m.t_sg, &m.t_gs, &m.t_gg}) {
        if (v->size() != arcs) throw py::value_error("arc arrays differ in length");
    }
    if (m.node_count < 0 || m.in_off.size() != m.out_off.size() ||
        m.straight_off.size() != arcs + 1) {
        throw py::value_error("adjacency offsets do not fit the map");
    }
    build_exact_graphs(m);
    return m;
}

py::tuple search(const MapArrays& map, const WindowTable& table, const py::buffer& stop,
                 const py::buffer& passing, const py::buffer& departure,
                 const py::buffer& nodes, const py::buffer& counts, int32_t start,
                 int32_t goal, double start_time, double start_heading, double start_latest,
                 int32_t agv, int64_t max_pops, double max_seconds, int64_t tie_budget) {
    HeuristicView h;
    auto [stop_p, stop_n] = view<double>(stop, "stop");
    auto [pass_p, pass_n] = view<double>(passing, "passing");
    std::tie(h.departure, h.departure_size) = view<double>(departure, "departure");
    std::tie(h.nodes, h.nodes_size) = view<double>(nodes, "nodes");
    std::tie(h.counts, h.counts_size) = view<uint16_t>(counts, "counts");
    h.stop = stop_p;
    h.passing = pass_p;
    const auto arcs = static_cast<size_t>(map.arc_count);
    if (stop_n != arcs || pass_n != arcs || (h.departure_size && h.departure_size != arcs) ||
        (h.counts_size && h.counts_size != 3 * arcs) ||
        (!h.departure_size && h.nodes_size != static_cast<size_t>(map.node_count))) {
        throw py::value_error("the heuristic table does not fit the map");
    }
    if (start < 0 || start >= map.node_count || goal < 0 || goal >= map.node_count) {
        throw py::value_error("start or goal is not a node of the map");
    }
    SearchRequest req;
    req.start = start;
    req.goal = goal;
    req.start_time = start_time;
    req.start_heading = start_heading;
    req.start_latest = start_latest;
    req.agv = agv;
    req.max_pops = max_pops;
    req.max_seconds = max_seconds;
    req.tie_budget = tie_budget;
    SearchResult result;
    {
        // The buffers stay alive (the caller holds them) and nothing else Python is read;
        // the window arrays do not change while the search reads them.
        py::gil_scoped_release release;
        std::shared_lock<std::shared_mutex> reading(table.mutex());
        result = plan_sipp(map, table, h, req);
    }
    py::list steps(result.steps.size());  // sized at once: appending was reallocations
    for (size_t i = 0; i < result.steps.size(); ++i) {
        const StepOut& s = result.steps[i];
        steps[i] = py::make_tuple(s.node, s.atime, s.dtime, s.tnode, s.heading_in,
                                  s.heading_out, s.arc_in);
    }
    return py::make_tuple(static_cast<int>(result.status), steps, result.popped,
                          result.expanded, result.generated, result.reopened);
}

template <class T>
py::bytes as_bytes(const std::vector<T>& v) {
    return py::bytes(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}

py::tuple exact(const MapArrays& map, int32_t target) {
    if (target < 0 || target >= map.node_count) throw py::value_error("target is not a node");
    ExactTables t;
    {
        py::gil_scoped_release release;
        t = exact_tables(map, target);
    }
    return py::make_tuple(as_bytes(t.stop), as_bytes(t.passing), as_bytes(t.departure),
                          as_bytes(t.counts));
}

// A change of the window arrays: it waits (GIL released) until no search reads them. When
// none does, it takes the lock at once: releasing and retaking the GIL around every one
// of a route's windows made each add twice as slow (0.7 against 0.39 µs).
template <class R, class... Args>
auto changing(R (WindowTable::*method)(Args...)) {
    return [method](WindowTable& table, Args... args) -> R {
        std::unique_lock<std::shared_mutex> writing(table.mutex(), std::try_to_lock);
        if (!writing.owns_lock()) {
            py::gil_scoped_release release;
            writing.lock();
        }
        return (table.*method)(args...);
    };
}

}  // namespace

PYBIND11_MODULE(_engine, m) {
    m.doc() = "The compiled SIPP planning engine (see app/core/native_search.py).";

    py::class_<WindowTable>(m, "WindowTable")
        .def(py::init<double>(), py::arg("clearance"))
        .def("add_node", changing(&WindowTable::add_node))
        .def("remove_node", changing(&WindowTable::remove_node))
        .def("add_lane", changing(&WindowTable::add_lane))
        .def("remove_lane", changing(&WindowTable::remove_lane))
        .def("clear", changing(&WindowTable::clear))
        .def_property_readonly("clearance", &WindowTable::clearance)
        .def_property_readonly("node_window_count", &WindowTable::node_window_count)
        .def_property_readonly("lane_window_count", &WindowTable::lane_window_count)
        .def("first_conflict", [](const WindowTable& t, const py::buffer& nodes,
                                  const py::buffer& starts, const py::buffer& ends,
                                  const py::buffer& lanes, const py::buffer& lane_starts,
                                  const py::buffer& lane_ends, const py::buffer& directions,
                                  int32_t exclude) {
            auto [node_p, n_nodes] = view<int32_t>(nodes, "nodes");
            auto [start_p, n_starts] = view<double>(starts, "starts");
            auto [end_p, n_ends] = view<double>(ends, "ends");
            auto [lane_p, n_lanes] = view<int32_t>(lanes, "lanes");
            auto [lstart_p, n_lstarts] = view<double>(lane_starts, "lane_starts");
            auto [lend_p, n_lends] = view<double>(lane_ends, "lane_ends");
            auto [dir_p, n_dirs] = view<int32_t>(directions, "directions");
            if (n_starts != n_nodes || n_ends != n_nodes || n_lstarts != n_lanes ||
                n_lends != n_lanes || n_dirs != n_lanes) {
                throw py::value_error("first_conflict: the arrays differ in length");
            }
            py::gil_scoped_release release;  // the buffers stay alive: the caller holds them
            std::shared_lock<std::shared_mutex> reading(t.mutex());
            return t.first_conflict(node_p, start_p, end_p, n_nodes, lane_p, lstart_p, lend_p,
                                    dir_p, n_lanes, exclude);
        })
        .def("safe_intervals", [](const WindowTable& t, int32_t node, int32_t exclude) {
            SafeIntervals s;
            {
                // Wait for the lock without the GIL: a change that holds the lock may be
                // waiting to take the GIL back.
                py::gil_scoped_release release;
                std::shared_lock<std::shared_mutex> reading(t.mutex());
                t.safe_intervals(node, exclude, s);
            }
            return py::make_tuple(s.los, s.his);
        });

    py::class_<MapArrays>(m, "MapArrays")
        .def(py::init(&make_map))
        .def_readonly("node_count", &MapArrays::node_count)
        .def_readonly("arc_count", &MapArrays::arc_count);

    m.def("search", &search);
    m.def("exact_tables", &exact);
    m.def("turn_angle", &agv::turn_angle);
}
