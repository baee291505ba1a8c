// Outside control (Simulation::set_command, decisions.md D57): the command
// replaces the controllers' for one step, clipped to the vehicle's limits; the
// audit still counts the vehicle; without commands the run is unchanged.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "lanefree/math.hpp"
#include "lanefree/scenario_io.hpp"
#include "lanefree/simulation.hpp"

namespace lanefree {
namespace {

std::shared_ptr<const Model> etoile20() {
  return std::make_shared<const Model>(load_scenario(
      std::string(LANEFREE_SOURCE_DIR) + "/scenarios/etoile-20.toml", {"simulation.duration=20"}));
}

const Row* row_of(const std::vector<Row>& rows, int id) {
  for (const Row& r : rows)
    if (r.id == id) return &r;
  return nullptr;
}

TEST(OutsideControl, ReplacesTheCommandForOneStepAndTheAuditCountsTheVehicle) {
  const auto model = etoile20();
  Simulation sim(model);
  std::vector<Row> rows;
  for (int k = 0; k < 50; ++k) sim.step(rows);
  ASSERT_GT(sim.state().size(), 0U);
  const int id = sim.trips()[static_cast<size_t>(sim.state().trip[0])].id;
  const double v0 = sim.state().v[0];
  ASSERT_GT(v0, 1.0);
  const std::int64_t steps_before = sim.audit().vehicle_steps;
  sim.set_command(id, -2.0, 0.01);
  sim.step(rows);
  const Row* r = row_of(rows, id);
  ASSERT_NE(r, nullptr);
  EXPECT_EQ(r->F, -2.0);
  EXPECT_EQ(r->delta, 0.01);
  EXPECT_EQ(sim.audit().vehicle_steps - steps_before, static_cast<std::int64_t>(rows.size()));
  // consumed by that step: the controllers decide the next one
  sim.step(rows);
  r = row_of(rows, id);
  ASSERT_NE(r, nullptr);
  EXPECT_FALSE(r->F == -2.0 && r->delta == 0.01);
}

TEST(OutsideControl, ClippedToTheVehicleLimitsAndFiniteOnly) {
  const auto model = etoile20();
  const VehicleParams& vp = model->params().vehicle;
  Simulation sim(model);
  std::vector<Row> rows;
  for (int k = 0; k < 30; ++k) sim.step(rows);
  const int id = sim.trips()[static_cast<size_t>(sim.state().trip[0])].id;
  sim.set_command(id, 50.0, -2.0);
  sim.step(rows);
  const Row* r = row_of(rows, id);
  ASSERT_NE(r, nullptr);
  EXPECT_EQ(r->F, std::min(vp.F_max, (vp.v_max - r->v) / model->params().simulation.dt));
  EXPECT_EQ(r->delta, -deg2rad(vp.delta_max_deg));
  EXPECT_THROW(sim.set_command(id, std::nan(""), 0.0), std::invalid_argument);
  EXPECT_THROW(sim.set_command(id, 0.0, INFINITY), std::invalid_argument);
  // an id not on the network is ignored
  sim.set_command(1000000, 0.0, 0.0);
  EXPECT_NO_THROW(sim.step(rows));
}

TEST(OutsideControl, WithoutCommandsTheRunIsUnchanged) {
  const auto model = etoile20();
  Simulation a(model), b(model);
  std::vector<Row> ra, rb;
  for (int k = 0; k < 100; ++k) {
    a.step(ra);
    // a command for a vehicle that is never on the network leaves the step as it is
    b.set_command(1000000, 0.0, 0.0);
    b.step(rb);
    ASSERT_EQ(ra.size(), rb.size());
    for (size_t i = 0; i < ra.size(); ++i) {
      ASSERT_EQ(ra[i].id, rb[i].id);
      ASSERT_EQ(ra[i].x, rb[i].x);
      ASSERT_EQ(ra[i].F, rb[i].F);
      ASSERT_EQ(ra[i].delta, rb[i].delta);
    }
  }
}

}  // namespace
}  // namespace lanefree
