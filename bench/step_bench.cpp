// Throughput of the simulation (Google Benchmark): whole runs and busy networks
// at 1 and 2 threads, and the hot kernels. docs/benchmarks.md explains the
// counters and keeps the figures measured on the project's machine (bench/results/).
//
// Counters: real_time_factor (simulated s per wall s), vehicle_updates_per_s (one
// vehicle advanced one step, every stage included), pair_evals_per_s (ego-neighbour
// pairs of the interaction potential), ns_per_vehicle_step, on_network (mean
// vehicles on the network over the timed steps).
#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "lanefree/collision.hpp"
#include "lanefree/generator.hpp"
#include "lanefree/run.hpp"
#include "lanefree/scenario_io.hpp"
#include "lanefree/simulation.hpp"
#include "lanefree/vehicle_model.hpp"

namespace {

std::shared_ptr<const lanefree::Model> model_of(const std::string& file) {
  const std::string path = std::string(LANEFREE_SOURCE_DIR) + "/scenarios/" + file;
  return std::make_shared<const lanefree::Model>(lanefree::load_scenario(path));
}

// advance a scenario to `warm_s`, then time steps with the network as it is then
void BM_Step(benchmark::State& state, const std::string& file, double warm_s) {
  auto model = model_of(file);
  std::vector<lanefree::Row> rows;
  auto warmed = [&] {
    auto sim = std::make_unique<lanefree::Simulation>(model);
    while (sim->time() < warm_s && !sim->finished()) sim->step(rows);
    return sim;
  };
  auto sim = warmed();
  const double vehicles = static_cast<double>(sim->state().size());
  std::int64_t updates = 0;
  for (auto _ : state) {
    sim->step(rows);
    updates += static_cast<std::int64_t>(rows.size());
    if (sim->finished()) {
      // start again from the warmed-up state, off the clock
      state.PauseTiming();
      sim = warmed();
      state.ResumeTiming();
    }
  }
  state.counters["vehicles_at_start"] = vehicles;
  state.counters["vehicle_updates_per_s"] =
      benchmark::Counter(static_cast<double>(updates), benchmark::Counter::kIsRate);
}
BENCHMARK_CAPTURE(BM_Step, etoile20_busy, std::string("etoile-20.toml"), 15.0)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Step, dense_busy, std::string("etoile-dense.toml"), 200.0)->Unit(benchmark::kMillisecond);

// the counters of `steps` steps that took `wall` s
void report(benchmark::State& state, double wall, double simulated, std::int64_t updates,
            std::int64_t pairs, double vehicle_steps_per_step) {
  state.SetIterationTime(wall);
  state.counters["real_time_factor"] = simulated / wall;
  state.counters["vehicle_updates_per_s"] = static_cast<double>(updates) / wall;
  state.counters["pair_evals_per_s"] = static_cast<double>(pairs) / wall;
  state.counters["ns_per_vehicle_step"] = updates > 0 ? 1e9 * wall / static_cast<double>(updates) : 0.0;
  state.counters["pairs_per_vehicle_step"] =
      updates > 0 ? static_cast<double>(pairs) / static_cast<double>(updates) : 0.0;
  state.counters["on_network"] = vehicle_steps_per_step;
}

// The rush hour (etoile-rush.toml, seed 1), the whole run: 1695 s simulated
void BM_RushHour(benchmark::State& state) {
  const auto threads = static_cast<int>(state.range(0));
  auto model = model_of("etoile-rush.toml");
  std::vector<lanefree::Row> rows;
  for (auto _ : state) {
    lanefree::Simulation sim(model, threads);
    const auto t0 = std::chrono::steady_clock::now();
    std::int64_t steps = 0;
    while (!sim.finished()) {
      sim.step(rows);
      ++steps;
    }
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const lanefree::Audit& a = sim.audit();
    report(state, wall, sim.time(), a.vehicle_steps, a.neighbor_pairs,
           static_cast<double>(a.vehicle_steps) / static_cast<double>(std::max<std::int64_t>(1, steps)));
  }
}
BENCHMARK(BM_RushHour)->Arg(1)->Arg(2)->Iterations(1)->UseManualTime()->Unit(benchmark::kSecond);

// A large generated roundabout: 16 even branches, R_in 100 m, R_out 140 m, halves
// 10 m wide and 800 m long (long approaches: the network holds 1000 vehicles only
// when they spend long enough on it; entries take at most about 6 vehicles a
// second in all), and a demand of `per_minute` vehicles a minute
std::shared_ptr<const lanefree::Model> large_roundabout(double per_minute) {
  lanefree::GeometryDef g;
  g.inner_radius = 100.0;
  g.outer_radius = 140.0;
  for (int k = 0; k < 16; ++k)
    g.branches.push_back({fmt::format("b{}", k), 22.5 * k, 10.0, 10.0, 800.0});
  const std::string text = lanefree::roundabout_toml("bench-large", g, 1, per_minute, 1800.0);
  return std::make_shared<const lanefree::Model>(lanefree::parse_scenario(text, "bench-large"));
}

// The large roundabout with about `target` vehicles on the network: warmed up (off
// the clock) until that many are on it or 900 s have been simulated (the label
// says where the warm-up ended; on_network how many were there), then 100 steps
// (10 s) timed at each thread count, the same simulation going on from one count
// to the next
void BM_LargeRoundabout(benchmark::State& state) {
  const auto target = static_cast<std::size_t>(state.range(0));
  const auto threads = static_cast<int>(state.range(1));
  // demand a little above what keeps `target` on the network (vehicles stay
  // about a minute on it), so that the warm-up ends
  const double per_minute = 1.5 * static_cast<double>(target);
  static std::map<std::size_t, std::unique_ptr<lanefree::Simulation>> warmed;
  auto& sim = warmed[target];
  std::vector<lanefree::Row> rows;
  if (!sim) {
    sim = std::make_unique<lanefree::Simulation>(large_roundabout(per_minute), 2);
    while (sim->state().size() < target && sim->time() < 900.0 && !sim->finished()) sim->step(rows);
  }
  state.SetLabel(fmt::format("warmed to t={:.0f}s", sim->time()));
  sim->set_threads(threads);
  constexpr int kSteps = 100;
  for (auto _ : state) {
    const lanefree::Audit before = sim->audit();
    const double t_before = sim->time();
    const auto t0 = std::chrono::steady_clock::now();
    int steps = 0;
    for (; steps < kSteps && !sim->finished(); ++steps) sim->step(rows);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const lanefree::Audit& a = sim->audit();
    const std::int64_t updates = a.vehicle_steps - before.vehicle_steps;
    report(state, wall, sim->time() - t_before, updates, a.neighbor_pairs - before.neighbor_pairs,
           static_cast<double>(updates) / std::max(1, steps));
  }
}
BENCHMARK(BM_LargeRoundabout)
    ->ArgNames({"vehicles", "threads"})
    ->ArgsProduct({{100, 300, 1000}, {1, 2}})
    ->Iterations(1)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

void BM_ExactStep(benchmark::State& state) {
  lanefree::VehicleState s{0.0, 0.0, 0.3, 12.0};
  for (auto _ : state) {
    s = lanefree::step_exact(s, {0.2, 0.05}, 4.2, 0.1);
    if (s.v > 20.0) s.v = 12.0;
    benchmark::DoNotOptimize(s);
  }
}
BENCHMARK(BM_ExactStep);

void BM_Collide(benchmark::State& state) {
  const lanefree::Body a{{0.0, 0.0}, 0.2, 4.2, 1.7};
  lanefree::Body b{{3.0, 1.0}, 1.3, 4.2, 1.7};
  for (auto _ : state) {
    b.theta += 0.01;
    benchmark::DoNotOptimize(lanefree::collide(a, b));
  }
}
BENCHMARK(BM_Collide);

}  // namespace

BENCHMARK_MAIN();
