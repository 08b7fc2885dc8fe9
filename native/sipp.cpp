// See sipp.hpp. Names follow app/core/sipp.py (SippEnvironment) and search.py (astar) so
// the two can be read side by side; every comparison and tolerance is the Python one.
#include "sipp.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <optional>
#include <unordered_map>

namespace agv {

double turn_angle(double from, double to) {
    const double diff = std::fmod(std::fabs(to - from), 360.0);
    const double angle = std::min(diff, 360.0 - diff);
    return angle < 1.0 ? 0.0 : angle;  // under 1° counts as straight on (§1)
}

namespace {

constexpr double NaN = std::numeric_limits<double>::quiet_NaN();

// A stopped state (node, arc arrived on or -1 at the start, safe interval index) and its
// best cost so far; `version` tells a heap entry superseded by a better one.
struct State {
    int32_t node;
    int32_t arc_in;
    int32_t j;
    double g;
    int32_t count;
    uint32_t version;
    bool expanded;
    int32_t parent_run;  // the run that stopped here (-1 at the start)
    double departure;    // that run's departure and this arrival (the move's payload)
    double arrival;
};

// A straight run in progress: arcs a_1 … a_k left from state `origin` (sipp.Run).
struct Run {
    int32_t origin;
    int32_t parent;  // the run one arc shorter, -1 for the first arc
    int32_t arc;
    int32_t k;
    double enter;     // offset (from departure) of entering this arc
    double stop_off;  // offset of stopping at its head, NaN if impossible
    double pass_off;  // offset of passing its head at speed, NaN if impossible
    // Departures that clear every node and lane before this arc: built in `allowed`, kept
    // in the search's pool (allowed_at, allowed_n) once the run is in the open list.
    Spans allowed;
    int32_t count;  // stops and turns once this run has stopped
    uint32_t allowed_at = 0;
    uint32_t allowed_n = 0;
};

// An open-list entry: key >= 0 is a state, ~key a run. Ordered as search.astar's tuple
// (f rounded to 1e-6, least count at the end, deeper first, first pushed first). Kept to
// 40 bytes: the heap moves entries about on every push and pop.
struct Entry {
    double f;
    double g;
    int64_t tie;
    int32_t least;  // stops and turns so far plus the fewest still to make (integers)
    int32_t key;
    uint32_t version;
    int32_t count;
};

struct Later {
    bool operator()(const Entry& a, const Entry& b) const {
        if (a.f != b.f) return a.f > b.f;
        if (a.least != b.least) return a.least > b.least;
        if (a.g != b.g) return a.g < b.g;  // deeper (later) first
        return a.tie > b.tie;
    }
};

double round6(double x) { return std::nearbyint(x * 1e6) / 1e6; }

bool better(double g, int32_t count, const State& old) {
    return g < old.g - TIME_EPS || (g <= old.g + TIME_EPS && count < old.count);
}

// A map from dense keys (node or arc numbers) to values, kept from one search to the next:
// a slot per key in a flat array, the values in a pool whose entries keep their capacity
// (`clear()`ed, not freed), and only the keys used are reset. As unordered_maps, every
// entry was a node to allocate and free again, and hashing besides (perf).
template <class T>
class SlotMap {
public:
    // Empty, for keys below `keys`.
    void reset(size_t keys) {
        for (size_t k : used_keys_) slot_[k] = -1;
        used_keys_.clear();
        for (size_t i = 0; i < used_; ++i) pool_[i].clear();
        used_ = 0;
        if (slot_.size() < keys) slot_.resize(keys, -1);
    }
    // The value of `key`, and whether it was just made (empty).
    std::pair<T*, bool> get(size_t key) {
        int32_t& slot = slot_[key];
        if (slot >= 0) return {&pool_[static_cast<size_t>(slot)], false};
        slot = static_cast<int32_t>(used_++);
        used_keys_.push_back(key);
        if (pool_.size() < used_) pool_.emplace_back();
        return {&pool_[static_cast<size_t>(slot)], true};
    }
    size_t pooled() const { return pool_.size(); }  // values made so far

private:
    std::vector<int32_t> slot_;  // per key: its value's index in pool_, -1 none
    std::vector<size_t> used_keys_;
    std::deque<T> pool_;  // a deque: growing it moves no value a caller still holds
    size_t used_ = 0;
};

// What a search allocates, kept per thread from one search to the next and cleared, so
// their capacity stays: fresh per search, the large ones were mapped and unmapped again
// each time and freeing the rest cost a malloc_consolidate (perf).
struct Buffers {
    std::vector<State> states;
    std::unordered_map<uint64_t, int32_t> state_index;
    std::vector<Run> runs;
    std::vector<Span> pool;  // every open run's departures, one after another
    std::vector<Entry> heap;
    SlotMap<SafeIntervals> safe;  // per node, of holders other than the AGV's
    // Per (arc, entered from a stop?): per count, the absolute times some run already
    // entered it at, in the order counts first appeared (sipp._entered).
    SlotMap<std::vector<std::pair<int32_t, Spans>>> entered;

    void clear() {
        // A search far larger than most gives its memory back rather than keep it: what a
        // thread keeps stays a few MiB (a server has dozens of worker threads).
        constexpr size_t KEEP = 1 << 14;
        if (runs.capacity() > KEEP || states.capacity() > KEEP || entered.pooled() > KEEP) {
            *this = Buffers();
            return;
        }
        states.clear();
        state_index.clear();
        runs.clear();
        pool.clear();
        heap.clear();
        safe.reset(0);
        entered.reset(0);
    }
};

Buffers& thread_buffers() {
    thread_local Buffers buffers;
    return buffers;
}

class Search {
public:
    Search(const MapArrays& map, const WindowTable& table, const HeuristicView& h,
           const SearchRequest& req)
        : map_(map), table_(table), h_(h), req_(req), n_(map.arc_count),
          began_(std::chrono::steady_clock::now()), buffers_(thread_buffers()),
          states_(buffers_.states), state_index_(buffers_.state_index), runs_(buffers_.runs),
          pool_(buffers_.pool), heap_(buffers_.heap), safe_(buffers_.safe),
          entered_(buffers_.entered) {
        // The buffers come cleared (the last search's destructor did it): sized here.
        safe_.reset(static_cast<size_t>(map.node_count));
        entered_.reset(2 * static_cast<size_t>(map.arc_count));
    }
    ~Search() { buffers_.clear(); }
    Search(const Search&) = delete;
    Search& operator=(const Search&) = delete;

    SearchResult run();

private:
    const MapArrays& map_;
    const WindowTable& table_;
    const HeuristicView& h_;
    const SearchRequest& req_;
    const int32_t n_;
    const std::chrono::steady_clock::time_point began_;

    Buffers& buffers_;
    std::vector<State>& states_;
    std::unordered_map<uint64_t, int32_t>& state_index_;
    std::vector<Run>& runs_;
    std::vector<Span>& pool_;
    std::vector<Entry>& heap_;  // a binary heap by Later (std::push_heap / pop_heap)
    int64_t tie_ = 0;
    SlotMap<SafeIntervals>& safe_;
    SlotMap<std::vector<std::pair<int32_t, Spans>>>& entered_;
    std::vector<char> goal_line_;
    bool goal_line_built_ = false;
    double goal_free_ = INF;
    SearchResult result_;

    // -- the map ------------------------------------------------------------------------
    template <class F>
    void each(const std::vector<int32_t>& off, const std::vector<int32_t>& list, int32_t i,
              F&& f) const {
        for (int32_t p = off[static_cast<size_t>(i)]; p < off[static_cast<size_t>(i) + 1]; ++p)
            f(list[static_cast<size_t>(p)]);
    }
    bool has_straight(int32_t arc) const {
        return map_.straight_off[static_cast<size_t>(arc)] <
               map_.straight_off[static_cast<size_t>(arc) + 1];
    }
    double rotation(double angle) const { return map_.rotation_time * angle / 90.0; }

    const SafeIntervals& safe(int32_t node) {
        auto [s, fresh] = safe_.get(static_cast<size_t>(node));
        if (fresh) table_.safe_intervals(node, req_.agv, *s);
        return *s;
    }

    double latest(const State& s) {
        if (s.arc_in == -1 && s.node == req_.start && s.j == 0) return req_.start_latest;
        return safe(s.node).his[static_cast<size_t>(s.j)];
    }

    const std::vector<char>& goal_line();
    double at_start() const;
    double count_to_go_state(const State& s);
    double count_to_go_run(const Run& r);

    // -- the open list --------------------------------------------------------------------
    void push_state(int32_t node, int32_t arc_in, int32_t j, double g, int32_t count,
                    double h, int32_t parent_run, double departure, double arrival);
    void push_run(Run&& run, double g, int32_t count, double h);

    // -- moves --------------------------------------------------------------------------
    void leave(int32_t id, double g, int32_t count);
    std::optional<Run> make_run(int32_t origin, int32_t parent, int32_t arc, double enter,
                                bool stopped, Spans allowed, int32_t count) const;
    double bound(const Run& run, double g) const;
    void advance(int32_t id);
    void stops(int32_t id, int32_t node);
    Spans uncovered(int32_t arc, bool stopped, double enter, Spans allowed, int32_t count);
    Spans scratch_, presence_, forbidden_;  // reused buffers of uncovered and clear
    Spans clear(const Run& run, int32_t node, double at, double enter, double leave);

    std::vector<StepOut> path_to(int32_t id) const;
    double elapsed_seconds() const {
        return std::chrono::duration<double>(std::chrono::steady_clock::now() - began_)
            .count();
    }
};

const std::vector<char>& Search::goal_line() {
    // The arcs from which straight on, with no turn, leads to the goal.
    if (goal_line_built_) return goal_line_;
    goal_line_built_ = true;
    goal_line_.assign(static_cast<size_t>(n_), 0);
    std::vector<int32_t> stack;
    each(map_.in_off, map_.in_arcs, req_.goal, [&](int32_t a) {
        goal_line_[static_cast<size_t>(a)] = 1;
        stack.push_back(a);
    });
    while (!stack.empty()) {
        const int32_t a = stack.back();
        stack.pop_back();
        each(map_.in_off, map_.in_arcs, map_.tail[static_cast<size_t>(a)], [&](int32_t p) {
            if (goal_line_[static_cast<size_t>(p)]) return;
            bool straight_on = false;
            each(map_.straight_off, map_.straight, p,
                 [&](int32_t c) { straight_on = straight_on || c == a; });
            if (straight_on) {
                goal_line_[static_cast<size_t>(p)] = 1;
                stack.push_back(p);
            }
        });
    }
    return goal_line_;
}

double Search::at_start() const {
    // HeuristicTable.at_start: lower bound from a stopped start, heading given or free.
    if (req_.start == req_.goal) return 0.0;
    if (h_.departure_size == 0) return h_.nodes[req_.start];
    double best = INF;
    each(map_.out_off, map_.out_arcs, req_.start, [&](int32_t b) {
        const double rot = std::isnan(req_.start_heading)
            ? 0.0 : rotation(turn_angle(req_.start_heading, map_.heading[static_cast<size_t>(b)]));
        best = std::min(best, rot + h_.departure[b]);
    });
    return best;
}

double Search::count_to_go_state(const State& s) {
    if (s.node == req_.goal) return 0.0;
    if (h_.counts_size && s.arc_in >= 0) return h_.counts[2 * n_ + s.arc_in];
    if (h_.counts_size) {  // the start: turned (or not) onto some arc, then that run's stop
        bool any = false;
        double best = 0.0;
        each(map_.out_off, map_.out_arcs, s.node, [&](int32_t b) {
            const bool turns = !std::isnan(req_.start_heading) &&
                turn_angle(req_.start_heading, map_.heading[static_cast<size_t>(b)]) > 0;
            const double v = 1.0 + (turns ? 1.0 : 0.0) + h_.counts[b];
            best = any ? std::min(best, v) : v;
            any = true;
        });
        return best;
    }
    const auto& line = goal_line();
    bool hits = false;
    auto look = [&](int32_t b) { hits = hits || line[static_cast<size_t>(b)]; };
    if (s.arc_in >= 0) each(map_.straight_off, map_.straight, s.arc_in, look);
    else each(map_.out_off, map_.out_arcs, s.node, look);
    return hits ? 1.0 : 2.0;
}

double Search::count_to_go_run(const Run& r) {
    if (h_.counts_size) return h_.counts[r.arc + (r.parent < 0 ? 0 : n_)];
    return goal_line()[static_cast<size_t>(r.arc)] ? 0.0 : 1.0;
}

void Search::push_state(int32_t node, int32_t arc_in, int32_t j, double g, int32_t count,
                        double h, int32_t parent_run, double departure, double arrival) {
    // The arc arrived on fixes the node (its head); only the start has none.
    const uint64_t key = (static_cast<uint64_t>(static_cast<uint32_t>(arc_in + 1)) << 32) |
                         static_cast<uint32_t>(j);
    auto [it, fresh] = state_index_.try_emplace(key, static_cast<int32_t>(states_.size()));
    if (fresh) {
        states_.push_back(State{node, arc_in, j, g, count, 0, false, parent_run, departure,
                                arrival});
    } else if (!better(g, count, states_[static_cast<size_t>(it->second)])) {
        return;
    }
    State& s = states_[static_cast<size_t>(it->second)];
    s.g = g;
    s.count = count;
    s.parent_run = parent_run;
    s.departure = departure;
    s.arrival = arrival;
    ++s.version;
    heap_.push_back(Entry{round6(g + h), g, tie_++,
                          count + static_cast<int32_t>(count_to_go_state(s)), it->second,
                          s.version, count});
    std::push_heap(heap_.begin(), heap_.end(), Later());
    ++result_.generated;
}

void Search::push_run(Run&& run, double g, int32_t count, double h) {
    const int32_t id = static_cast<int32_t>(runs_.size());
    const auto least = count + static_cast<int32_t>(count_to_go_run(run));
    run.allowed_at = static_cast<uint32_t>(pool_.size());
    run.allowed_n = static_cast<uint32_t>(run.allowed.size());
    pool_.insert(pool_.end(), run.allowed.begin(), run.allowed.end());
    Spans().swap(run.allowed);  // its buffer back to the allocator now, not at the end
    runs_.push_back(std::move(run));
    heap_.push_back(Entry{round6(g + h), g, tie_++, least, ~id, 0, count});
    std::push_heap(heap_.begin(), heap_.end(), Later());
    ++result_.generated;
}

void Search::leave(int32_t id, double g, int32_t count) {
    const State s = states_[static_cast<size_t>(id)];
    const double heading = s.arc_in >= 0 ? map_.heading[static_cast<size_t>(s.arc_in)]
                                         : req_.start_heading;
    const double last = latest(s);
    each(map_.out_off, map_.out_arcs, s.node, [&](int32_t b) {
        const double angle = std::isnan(heading)
            ? 0.0 : turn_angle(heading, map_.heading[static_cast<size_t>(b)]);
        const double ready = g + rotation(angle);
        if (ready > last + TIME_EPS) return;
        const int32_t n = count + 1 + (angle > 0 ? 1 : 0);
        Spans allowed = uncovered(b, true, 0.0, Spans{{ready, last > ready ? last : ready}}, n);
        if (allowed.empty()) return;
        auto run = make_run(id, -1, b, 0.0, true, std::move(allowed), n);
        if (run) {
            const double h = bound(*run, ready);
            push_run(std::move(*run), ready, n, h);  // enter = 0
        }
    });
}

std::optional<Run> Search::make_run(int32_t origin, int32_t parent, int32_t arc, double enter,
                                    bool stopped, Spans allowed, int32_t count) const {
    const auto a = static_cast<size_t>(arc);
    const double stop = stopped ? map_.t_ss[a] : map_.t_gs[a];
    const double go = has_straight(arc) ? (stopped ? map_.t_sg[a] : map_.t_gg[a]) : NaN;
    if (std::isnan(stop) && std::isnan(go)) return std::nullopt;
    const int32_t k = parent < 0 ? 1 : runs_[static_cast<size_t>(parent)].k + 1;
    return Run{origin, parent, arc, k, enter,
               std::isnan(stop) ? NaN : enter + stop,
               std::isnan(go) ? NaN : enter + go,
               std::move(allowed), count};
}

double Search::bound(const Run& run, double g) const {
    // Admissible remaining time (from g = t_dep) of every stop this run can still make.
    double best = INF;
    if (!std::isnan(run.stop_off)) best = run.stop_off + h_.stop[run.arc];
    if (!std::isnan(run.pass_off)) {
        const double go = run.pass_off + h_.passing[run.arc];
        best = go < best ? go : best;
    }
    const double floor = goal_free_ - g;
    return best > floor ? best : floor;
}

void Search::advance(int32_t id) {
    const int32_t arc = runs_[static_cast<size_t>(id)].arc;
    const int32_t node = map_.head[static_cast<size_t>(arc)];
    if (!std::isnan(runs_[static_cast<size_t>(id)].stop_off) && h_.stop[arc] < INF) {
        stops(id, node);
    }
    const Run& run = runs_[static_cast<size_t>(id)];
    if (std::isnan(run.pass_off) || run.k >= map_.node_count) return;
    const Spans allowed = clear(run, node, run.pass_off, run.enter, run.pass_off);
    if (allowed.empty()) return;
    // Children go into runs_, which may move `run`: keep what the loop needs.
    const int32_t origin = run.origin, count = run.count;
    const double pass_off = run.pass_off;
    each(map_.straight_off, map_.straight, arc, [&](int32_t nxt) {
        Spans fresh = uncovered(nxt, false, pass_off, allowed, count);
        if (fresh.empty()) return;
        const double t = fresh[0].lo;
        auto child = make_run(origin, id, nxt, pass_off, false, std::move(fresh), count);
        if (!child) return;
        // g is the time it passes `node`: deeper runs go first among equal f.
        const double h = bound(*child, t);
        if (h < INF) push_run(std::move(*child), t + pass_off, count, h - pass_off);
    });
}

void Search::stops(int32_t id, int32_t node) {
    // A state per safe interval of the stop node, at its earliest arrival.
    const Run& run = runs_[static_cast<size_t>(id)];
    const double h = h_.stop[run.arc];
    const SafeIntervals& at = safe(node);
    int last = -1;
    for (const Span& s : clear(run, node, run.stop_off, run.enter, run.stop_off)) {
        const double arrival = s.lo + run.stop_off;
        const int j = at.find(arrival);
        if (j > last) {
            last = j;
            const double floor = goal_free_ - arrival;
            push_state(node, run.arc, j, arrival, run.count, h > floor ? h : floor, id, s.lo,
                       arrival);
        }
    }
}

Spans Search::uncovered(int32_t arc, bool stopped, double enter, Spans allowed,
                        int32_t count) {
    // The departures in `allowed` whose time of entering `arc` (at offset `enter`) no run
    // with at most `count` stops and turns has entered it at yet; recorded.
    const int64_t key = 2 * static_cast<int64_t>(arc) + (stopped ? 1 : 0);
    auto [found, first] = entered_.get(static_cast<size_t>(key));
    auto& levels = *found;
    Spans times;
    times.reserve(allowed.size());
    for (const Span& s : allowed) times.push_back({s.lo + enter, s.hi + enter});
    if (first) {
        levels.emplace_back(count, std::move(times));
        return allowed;
    }
    bool cut = false;
    for (auto& [c, covered] : levels) {
        if (c > count) continue;
        if (subtract_covered(times, covered, TIME_EPS, scratch_)) {
            cut = true;
            times.swap(scratch_);
        }
        if (times.empty()) return times;
    }
    bool stored = false;
    for (auto& [c, covered] : levels) {
        if (c == count) {
            covered = unite(covered, times);
            stored = true;
            break;
        }
    }
    if (!stored) levels.emplace_back(count, times);
    if (!cut) return allowed;
    for (Span& s : times) s = {s.lo - enter, s.hi - enter};
    return times;
}

Spans Search::clear(const Run& run, int32_t node, double at, double enter, double leave) {
    // The run's departures that also clear `node` at offset `at` and its arc over
    // [enter, leave] (offsets from the departure).
    const Span* own = pool_.data() + run.allowed_at;
    const size_t own_n = run.allowed_n;
    const double lo = own[0].lo, hi = own[own_n - 1].hi;
    const SafeIntervals& safe_at = safe(node);
    if (safe_at.los.empty()) return {};
    Spans allowed;
    if (!safe_at.free()) {
        shifted(safe_at.los, safe_at.his, at, lo, hi, presence_);
        allowed = intersect(own, own_n, presence_);
        if (allowed.empty()) return allowed;
    } else {
        allowed.assign(own, own + own_n);
    }
    const auto a = static_cast<size_t>(run.arc);
    const int32_t lane = map_.lane[a];
    if (table_.has_lane_windows(lane)) {
        forbidden_.clear();
        const int32_t direction = map_.direction[a];
        table_.lane_windows_from(lane, lo + enter, req_.agv, hi + leave,
                                 [&](const LaneWindow& w) {
            auto span = lane_forbidden(w.start, w.end, w.direction == direction, enter, leave);
            if (span) forbidden_.push_back(*span);
        });
        if (!forbidden_.empty()) allowed = subtract_open(allowed, forbidden_);
    }
    return allowed;
}

std::vector<StepOut> Search::path_to(int32_t id) const {
    // The states from the start to `id`, through each one's current parent run.
    std::vector<int32_t> chain_states;
    for (int32_t s = id;;) {
        chain_states.push_back(s);
        int32_t r = states_[static_cast<size_t>(s)].parent_run;
        if (r < 0) break;
        while (runs_[static_cast<size_t>(r)].parent >= 0) r = runs_[static_cast<size_t>(r)].parent;
        s = runs_[static_cast<size_t>(r)].origin;
    }
    std::vector<StepOut> steps;
    steps.push_back(StepOut{req_.start, req_.start_time, NaN, true, NaN, NaN, -1});
    std::vector<int32_t> chain;
    for (size_t i = chain_states.size() - 1; i-- > 0;) {  // from the start on, start skipped
        const State& s = states_[static_cast<size_t>(chain_states[i])];
        const double departure = s.departure;
        chain.clear();
        for (int32_t at = s.parent_run; at >= 0; at = runs_[static_cast<size_t>(at)].parent)
            chain.push_back(at);
        std::reverse(chain.begin(), chain.end());
        const auto heading_of = [&](int32_t run) {
            return map_.heading[static_cast<size_t>(runs_[static_cast<size_t>(run)].arc)];
        };
        steps.back().dtime = departure;
        steps.back().heading_out = heading_of(chain.front());
        for (size_t c = 0; c + 1 < chain.size(); ++c) {
            const Run& run = runs_[static_cast<size_t>(chain[c])];
            const double t = departure + run.pass_off;
            steps.push_back(StepOut{map_.head[static_cast<size_t>(run.arc)], t, t, false,
                                    map_.heading[static_cast<size_t>(run.arc)],
                                    heading_of(chain[c + 1]), run.arc});
        }
        const int32_t a = runs_[static_cast<size_t>(chain.back())].arc;
        steps.push_back(StepOut{map_.head[static_cast<size_t>(a)], s.arrival, NaN, true,
                                map_.heading[static_cast<size_t>(a)], NaN, a});
    }
    return steps;
}

SearchResult Search::run() {
    // The goal must be reached in its last safe interval: no arrival before it starts.
    const SafeIntervals& goal_safe = safe(req_.goal);
    goal_free_ = (!goal_safe.his.empty() && goal_safe.his.back() == INF)
        ? goal_safe.los.back() : INF;
    const double h0 = at_start();
    if (h0 < INF && goal_free_ < INF) {
        const double g = req_.start_time;
        const double floor = goal_free_ - g;
        push_state(req_.start, -1, 0, g, 0, floor > h0 ? floor : h0, -1, NaN, NaN);
    }
    bool have_goal = false;
    double goal_f = INF;
    int32_t goal_count = 0;
    int64_t extra = 0;
    while (!heap_.empty()) {
        std::pop_heap(heap_.begin(), heap_.end(), Later());
        const Entry e = heap_.back();
        heap_.pop_back();
        if (e.key >= 0 && states_[static_cast<size_t>(e.key)].version != e.version) continue;
        if (have_goal) {
            if (e.f > goal_f || extra >= req_.tie_budget) break;
            if (e.least >= goal_count) continue;
            ++extra;
        }
        ++result_.popped;
        if (e.key >= 0) {
            State& s = states_[static_cast<size_t>(e.key)];
            ++result_.expanded;
            result_.reopened += s.expanded ? 1 : 0;
            s.expanded = true;
        }
        if (result_.popped > req_.max_pops ||
            (result_.popped % 256 == 0 && elapsed_seconds() > req_.max_seconds)) {
            result_.status = SearchStatus::budget;
            result_.steps.clear();
            return std::move(result_);
        }
        if (e.key >= 0) {
            const State& s = states_[static_cast<size_t>(e.key)];
            if (s.node == req_.goal && latest(s) == INF) {
                if (!have_goal || e.count < goal_count) {
                    // Copied now: a later improvement may rewrite the parents on its way.
                    result_.steps = path_to(e.key);
                    have_goal = true;
                    goal_f = e.f;
                    goal_count = e.count;
                }
                continue;
            }
            leave(e.key, e.g, e.count);
        } else {
            advance(~e.key);
        }
    }
    result_.status = have_goal ? SearchStatus::found : SearchStatus::no_path;
    return std::move(result_);
}

}  // namespace

SearchResult plan_sipp(const MapArrays& map, const WindowTable& table, const HeuristicView& h,
                       const SearchRequest& request) {
    return Search(map, table, h, request).run();
}

}  // namespace agv
