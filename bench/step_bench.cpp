// Throughput of the simulation step and of its hot kernels (Google Benchmark).
// Results are reported as vehicle updates per second; docs/benchmarks.md keeps
// the figures measured on the project's machine.
#include <benchmark/benchmark.h>

#include <memory>
#include <string>
#include <vector>

#include "lanefree/collision.hpp"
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
