// lanefree._lanefree: the C++ library as a Python extension (pybind11). The
// Python package python/lanefree wraps it (overrides as a dict, pandas helpers);
// docs/python.md documents the API. Nothing here reimplements the library: a
// scenario loads through scenario_io, run() is run_scenario (run.cpp), the
// Simulation is lanefree::Simulation.
#include <Python.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <atomic>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "lanefree/model.hpp"
#include "lanefree/param_registry.hpp"
#include "lanefree/run.hpp"
#include "lanefree/scenario_io.hpp"
#include "lanefree/simulation.hpp"
#include "lanefree/version.hpp"

namespace py = pybind11;
using namespace lanefree;

namespace {

// nlohmann::json -> Python objects, through the json module (exact for every value we write)
py::object to_python(const nlohmann::json& j) {
  return py::module_::import("json").attr("loads")(j.dump());
}

template <class T>
py::array_t<T> array_of(const std::vector<T>& v) {
  py::array_t<T> a(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

py::array_t<double> array_of_rows(const std::vector<Row>& rows, double Row::*field) {
  py::array_t<double> a(static_cast<py::ssize_t>(rows.size()));
  double* d = a.mutable_data();
  for (const Row& r : rows) *d++ = r.*field;
  return a;
}

py::object numpy_strings(const std::vector<std::string>& s) {
  return py::module_::import("numpy").attr("array")(py::cast(s), "str");
}

py::dict derived_dict(const ScenarioDef& sc) {
  py::dict d;
  for (const DerivedSetting& s : sc.derived) {
    py::dict e;
    e["value"] = s.value;
    e["unit"] = s.unit;
    e["rule"] = s.rule;
    d[py::str(s.key)] = e;
  }
  return d;
}

// The Simulation with its model and the rows of its last step.
class PySimulation {
 public:
  explicit PySimulation(const ScenarioDef& sc)
      : model_(std::make_shared<const Model>(sc)), sim_(model_) {}

  // n steps, or fewer when the run finishes first; returns the steps taken
  int step(int n) {
    if (n < 0) throw py::value_error("step: n must be >= 0");
    int done = 0;
    py::gil_scoped_release nogil;
    while (done < n && !sim_.finished()) {
      sim_.step(rows_);
      ++done;
    }
    return done;
  }

  void set_command(int id, double F, double delta) {
    const WorldState& s = sim_.state();
    bool on = false;
    for (size_t i = 0; i < s.size() && !on; ++i)
      on = sim_.trips()[static_cast<size_t>(s.trip[i])].id == id;
    if (!on) throw py::key_error("set_command: vehicle " + std::to_string(id) + " is not on the network");
    sim_.set_command(id, F, delta);
  }

  py::dict state() const {
    const WorldState& s = sim_.state();
    std::vector<int> ids, origin, destination;
    std::vector<std::string> phase;
    for (size_t i = 0; i < s.size(); ++i) {
      const Trip& t = sim_.trips()[static_cast<size_t>(s.trip[i])];
      ids.push_back(t.id);
      origin.push_back(t.origin);
      destination.push_back(t.destination);
      phase.emplace_back(to_string(s.phase[i]));
    }
    py::dict d;
    d["id"] = array_of(ids);
    d["x"] = array_of(s.x);
    d["y"] = array_of(s.y);
    d["theta"] = array_of(s.theta);
    d["v"] = array_of(s.v);
    d["F"] = array_of(s.F);
    d["delta"] = array_of(s.delta);
    d["phase"] = numpy_strings(phase);
    d["origin"] = array_of(origin);
    d["destination"] = array_of(destination);
    d["progress"] = array_of(s.progress);
    d["v_desired"] = array_of(s.v_desired);
    d["leaving_by"] = array_of(s.leaving_by);
    return d;
  }

  // the last step's rows (trajectories.csv's columns): the state at its start
  // and the commands applied over it
  py::dict last_rows() const {
    std::vector<int> ids, conflict_with;
    std::vector<std::string> phase;
    std::vector<std::uint8_t> in_corridor;
    std::vector<int> conflict;
    for (const Row& r : rows_) {
      ids.push_back(r.id);
      phase.emplace_back(to_string(r.phase));
      in_corridor.push_back(r.in_corridor ? 1 : 0);
      conflict.push_back(r.conflict);
      conflict_with.push_back(r.conflict_with);
    }
    py::dict d;
    d["id"] = array_of(ids);
    d["x"] = array_of_rows(rows_, &Row::x);
    d["y"] = array_of_rows(rows_, &Row::y);
    d["theta"] = array_of_rows(rows_, &Row::theta);
    d["v"] = array_of_rows(rows_, &Row::v);
    d["F"] = array_of_rows(rows_, &Row::F);
    d["delta"] = array_of_rows(rows_, &Row::delta);
    d["phase"] = numpy_strings(phase);
    d["s_d"] = array_of_rows(rows_, &Row::s_d);
    d["in_corridor"] = array_of(in_corridor);
    d["offroad"] = array_of_rows(rows_, &Row::offroad);
    d["v_desired"] = array_of_rows(rows_, &Row::v_desired);
    d["conflict"] = array_of(conflict);
    d["conflict_with"] = array_of(conflict_with);
    return d;
  }

  py::list trips() const {
    py::list out;
    for (const Trip& t : sim_.trips()) {
      py::dict d;
      d["id"] = t.id;
      d["origin"] = t.origin;
      d["destination"] = t.destination;
      d["release_time"] = t.release_time;
      d["released"] = t.released;
      d["entered_time"] = t.entered_time;
      d["exit_time"] = t.exit_time;
      d["exit_branch"] = t.exit_branch;
      d["queued"] = t.queued;
      d["distance"] = t.distance;
      d["lateral"] = t.lateral;
      d["alpha"] = t.alpha;
      d["corridor_violations"] = t.corridor_violations;
      d["offroad_steps"] = t.offroad_steps;
      d["missed_exits"] = t.missed_exits;
      d["wrong_way_steps"] = t.wrong_way_steps;
      out.append(d);
    }
    return out;
  }

  py::object audit() const {
    py::object a = to_python(audit_to_json(sim_.audit()));
    a["line"] = audit_line(sim_.audit());
    return a;
  }

  double time() const { return sim_.time(); }
  std::int64_t steps() const { return sim_.state().step; }
  bool finished() const { return sim_.finished(); }
  std::size_t queued() const { return sim_.queued(); }
  void finalize() { sim_.finalize(); }

 private:
  std::shared_ptr<const Model> model_;
  Simulation sim_;
  std::vector<Row> rows_;
};

py::object run(const ScenarioDef& sc, const std::string& out, bool trajectories, bool replay) {
  RunOptions opt;
  opt.out_dir = out.empty() ? "runs/" + sc.name : out;  // the CLI's default
  opt.write_trajectories = trajectories;
  opt.write_replay = replay;
  std::atomic<bool> cancel{false};
  opt.cancel = &cancel;
  // Ctrl-C in the interpreter abandons the run (nothing is written), as in the CLI
  opt.progress = [&](double, double, size_t) {
    py::gil_scoped_acquire gil;
    if (PyErr_CheckSignals() != 0) cancel.store(true);
  };
  RunResult res;
  {
    py::gil_scoped_release nogil;
    res = run_scenario(sc, opt);
  }
  if (res.cancelled) throw py::error_already_set();
  nlohmann::json s = res.summary;
  s["timing"] = {{"wall_time_s", res.wall_seconds},
                 {"real_time_factor", res.wall_seconds > 0 ? res.simulated_seconds / res.wall_seconds : 0.0}};
  s["run_dir"] = opt.out_dir;
  s["audit"]["line"] = audit_line(res.audit);
  return to_python(s);
}

}  // namespace

PYBIND11_MODULE(_lanefree, m) {
  m.doc() = "lanefree: automated vehicles on lane-free roundabouts (C++ core)";
  m.attr("__version__") = kVersion;
  py::register_exception<ScenarioError>(m, "ScenarioError", PyExc_ValueError);

  py::class_<ScenarioDef>(m, "Scenario", "a loaded, validated scenario (lanefree.load / lanefree.parse)")
      .def_property_readonly("name", [](const ScenarioDef& s) { return s.name; })
      .def_property_readonly("source_path", [](const ScenarioDef& s) { return s.source_path; })
      .def_property_readonly("seed", [](const ScenarioDef& s) { return s.params.simulation.seed; })
      .def_property_readonly("duration", [](const ScenarioDef& s) { return s.params.simulation.duration; })
      .def_property_readonly("vehicle_count", [](const ScenarioDef& s) { return s.demand.vehicles.size(); })
      .def_property_readonly("derived", &derived_dict,
                             "the parameters derived from the geometry: key -> {value, unit, rule}")
      .def(
          "to_dict", [](const ScenarioDef& s) { return to_python(scenario_to_json(s)); },
          "the fully resolved parameters, as summary.json's `parameters`")
      .def(
          "demand", [](const ScenarioDef& s) {
            py::list out;
            for (const VehicleDemand& v : s.demand.vehicles) {
              py::dict d;
              d["release_time"] = v.release_time;
              d["origin"] = v.origin;
              d["destination"] = v.destination;
              d["lateral"] = v.lateral ? py::cast(*v.lateral) : py::none();
              d["speed"] = v.speed ? py::cast(*v.speed) : py::none();
              out.append(d);
            }
            return out;
          },
          "the demand's vehicles (listed and generated), one record each")
      .def("__repr__", [](const ScenarioDef& s) {
        return "<lanefree.Scenario '" + s.name + "' " + std::to_string(s.demand.vehicles.size()) + " vehicles>";
      });

  m.def(
      "_load", [](const std::string& path, const std::vector<std::string>& overrides) {
        return load_scenario(path, overrides);
      },
      py::arg("path"), py::arg("overrides"));
  m.def(
      "_parse",
      [](const std::string& text, const std::string& name, const std::vector<std::string>& overrides) {
        return parse_scenario(text, name, overrides);
      },
      py::arg("text"), py::arg("name"), py::arg("overrides"));
  m.def("_run", &run, py::arg("scenario"), py::arg("out"), py::arg("trajectories"), py::arg("replay"));
  m.def("_parameters", [] { return to_python(params_json()); });

  py::class_<PySimulation>(m, "Simulation", "a simulation to advance step by step")
      .def(py::init<const ScenarioDef&>(), py::arg("scenario"))
      .def("step", &PySimulation::step, py::arg("n") = 1,
           "advance n steps (fewer when the run finishes first); returns the steps taken")
      .def_property_readonly("time", &PySimulation::time, "simulated time (s)")
      .def_property_readonly("steps", &PySimulation::steps, "steps taken")
      .def_property_readonly("finished", &PySimulation::finished,
                             "every trip out, the duration reached, or stopped on a collision")
      .def_property_readonly("queued", &PySimulation::queued, "vehicles waiting at the branch ends")
      .def("state", &PySimulation::state,
           "the vehicles on the network now, as numpy arrays (F, delta: the commands of the last step)")
      .def("last_rows", &PySimulation::last_rows,
           "the last step's rows as numpy arrays (trajectories.csv's columns, t excepted)")
      .def("trips", &PySimulation::trips, "every trip of the demand, one dict each")
      .def("audit", &PySimulation::audit, "the audit so far, as summary.json's `audit`")
      .def("set_command", &PySimulation::set_command, py::arg("id"), py::arg("F"), py::arg("delta"),
           "replace the controllers' command (F m/s^2, delta rad) of vehicle id for the next step")
      .def("finalize", &PySimulation::finalize, "close the books: count the unfinished trips");
}
