// Python front end of the environment: kessler.Env, kessler.VectorEnv, configs and scenarios.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <fmt/core.h>

#include <cmath>

#include "bindings.hpp"
#include "kessler/astro/elements.hpp"
#include "kessler/env/vector_env.hpp"
#include "kessler/mission/config.hpp"

namespace py = pybind11;
using namespace kessler;

namespace {
// A seed from Python: a non-negative int below 2^64 (a negative one is refused, not wrapped).
std::uint64_t to_seed(const py::handle& v, const char* name) {
  if (!py::isinstance<py::int_>(v) || py::isinstance<py::bool_>(v))
    throw py::type_error(std::string(name) + " must be an int");
  const auto big = v.cast<py::int_>();
  if (big < py::int_(0) || big >= py::int_(py::module_::import("builtins").attr("pow")(2, 64)))
    throw py::value_error(std::string(name) + " must be in [0, 2**64), got " +
                          py::str(v).cast<std::string>());
  return v.cast<std::uint64_t>();
}

Config resolve_config(const py::object& config, const std::string& preset_name) {
  Config base = preset(preset_name);
  if (config.is_none()) return base;
  if (py::isinstance<py::str>(config)) {
    const std::string s = config.cast<std::string>();
    // a path, or TOML text when it contains a newline or '='
    if (s.find('\n') != std::string::npos || s.find('=') != std::string::npos)
      return config_from_toml(s, "<string>", base);
    return load_config(s, base);
  }
  if (py::isinstance<py::dict>(config)) {
    // {"section": {"key": value}} -> TOML via the fields table
    std::string text;
    for (auto item : config.cast<py::dict>()) {
      text += "[" + item.first.cast<std::string>() + "]\n";
      for (auto kv : item.second.cast<py::dict>()) {
        py::object v = py::reinterpret_borrow<py::object>(kv.second);
        std::string val;
        if (py::isinstance<py::bool_>(v)) val = v.cast<bool>() ? "true" : "false";
        else if (py::isinstance<py::str>(v)) val = "\"" + v.cast<std::string>() + "\"";
        else val = py::str(v).cast<std::string>();
        text += kv.first.cast<std::string>() + " = " + val + "\n";
      }
    }
    return config_from_toml(text, "<dict>", base);
  }
  throw py::type_error("config must be None, a path, TOML text or a dict of sections");
}

class PyEnv {
 public:
  PyEnv(const py::object& config, const std::string& preset_name, std::uint64_t seed)
      : m_env(resolve_config(config, preset_name)), m_seed(seed) {}
  explicit PyEnv(const Env& e) : m_env(e) {}

  py::tuple reset(const py::object& seed, const py::object& options) {
    std::uint64_t s = seed.is_none() ? m_seed + m_episode : to_seed(seed, "seed");
    ++m_episode;
    std::uint64_t hs = Env::default_hazard_seed(s);
    if (!options.is_none()) {
      auto d = options.cast<py::dict>();
      if (d.contains("hazard_seed")) hs = to_seed(d["hazard_seed"], "options['hazard_seed']");
    }
    m_env.reset(s, hs);
    py::dict info;
    info["scenario_seed"] = s;
    info["hazard_seed"] = hs;
    info["reason"] = "";
    return py::make_tuple(obs(), info);
  }

  py::tuple step(int action) {
    const StepResult r = m_env.step(action);
    py::dict info;
    info["reason"] = reason_name(r.reason);
    info["dv"] = r.dv;
    info["duration"] = r.duration;
    info["hazard"] = r.hazard;
    info["debris_visited"] = m_env.visited_count();
    return py::make_tuple(obs(), r.reward, r.terminated, r.truncated, info);
  }

  py::array_t<float> obs() const {
    py::array_t<float> a(m_env.obs_size());
    m_env.observe(a.mutable_data());
    return a;
  }
  py::array_t<bool> masks() const {
    const auto& m = m_env.action_mask();
    py::array_t<bool> a(static_cast<py::ssize_t>(m.size()));
    auto* p = a.mutable_data();
    for (size_t k = 0; k < m.size(); ++k) p[k] = m[k] != 0;
    return a;
  }
  py::list trace() const {
    py::list out;
    for (const auto& e : m_env.log().trace) {
      py::dict d;
      d["action"] = e.action;
      d["label"] = e.label;
      d["executed"] = e.executed;
      d["dv"] = e.dv;
      d["duration"] = e.duration;
      d["fuel_after"] = e.fuel_after;
      d["time_after"] = e.time_after;
      d["hazard"] = e.hazard;
      d["reward"] = e.reward;
      d["reason"] = reason_name(e.reason);
      out.append(d);
    }
    return out;
  }
  py::dict state() const {
    py::dict d;
    const auto& o = m_env.servicer_orbit();
    d["time"] = m_env.time();
    d["fuel"] = m_env.fuel_fraction();
    d["fuel_kms"] = m_env.fuel();
    d["eligible"] = m_env.refuel_eligible();
    d["a"] = o.a;
    d["i"] = o.i;
    d["raan"] = o.raan;
    d["u"] = astro::wrap_two_pi(o.u_at(m_env.time()));
    d["visited"] = m_env.visited_count();
    d["done"] = m_env.done();
    d["reason"] = reason_name(m_env.reason());
    return d;
  }
  py::list debris_table() const {
    py::list out;
    for (const auto& db : m_env.scenario().debris) {
      py::dict d;
      d["index"] = db.index;
      d["norad_id"] = db.norad_id;
      d["a"] = db.orbit.a;
      d["e"] = db.e;
      d["i"] = db.orbit.i;
      d["raan"] = db.orbit.raan;
      d["u"] = astro::wrap_two_pi(db.orbit.u_at(m_env.time()));
      d["visited"] = m_env.visited(db.index);
      out.append(d);
    }
    return out;
  }
  Env& env() { return m_env; }

 private:
  Env m_env;
  std::uint64_t m_seed = 0;
  std::uint64_t m_episode = 0;
};

}  // namespace

namespace {
void bind_transfer_plan(py::module_& m);
void bind_env(py::module_& m);
void bind_vector_env(py::module_& m);
}  // namespace

namespace kessler_py {

void bind_mission(py::module_& m) {
  m.attr("OBSERVATION_VERSION") = OBSERVATION_VERSION;
  m.def("presets", &preset_names);
  m.def(
      "config_toml",
      [](const py::object& config, const std::string& p) {
        return config_to_toml(resolve_config(config, p));
      },
      py::arg("config") = py::none(), py::arg("preset") = "paper", "The resolved configuration as TOML.");
  py::register_exception<ConfigError>(m, "ConfigError", PyExc_ValueError);
  bind_transfer_plan(m);
  bind_env(m);
  bind_vector_env(m);
}

}  // namespace kessler_py

namespace {

void bind_transfer_plan(py::module_& m) {
  py::class_<TransferPlan>(m, "TransferPlan")
      .def_readonly("dv", &TransferPlan::dv)
      .def_readonly("duration", &TransferPlan::duration)
      .def_readonly("feasible", &TransferPlan::feasible)
      .def_readonly("t_wait", &TransferPlan::t_wait)
      .def_readonly("t_hohmann", &TransferPlan::t_hohmann)
      .def_readonly("t_phasing", &TransferPlan::t_phasing)
      .def_readonly("t_correction", &TransferPlan::t_correction)
      .def_readonly("dv_hohmann", &TransferPlan::dv_hohmann)
      .def_readonly("dv_phasing", &TransferPlan::dv_phasing)
      .def_readonly("dv_correction", &TransferPlan::dv_correction)
      .def_readonly("theta", &TransferPlan::theta)
      .def_readonly("dtheta1", &TransferPlan::dtheta1)
      .def_readonly("k", &TransferPlan::k)
      .def_readonly("catch_up", &TransferPlan::catch_up)
      .def_readonly("lead", &TransferPlan::lead)
      .def_readonly("detour", &TransferPlan::detour)
      .def_readonly("t_start", &TransferPlan::t_start)
      .def_property_readonly("burns",
                             [](const TransferPlan& p) {
                               py::list out;
                               for (int k = 0; k < p.n_burns; ++k) {
                                 py::dict d;
                                 d["t"] = p.burns[k].t;
                                 d["dv"] = p.burns[k].dv;
                                 d["position"] =
                                     std::vector<double>{p.burns[k].position.x(), p.burns[k].position.y(),
                                                         p.burns[k].position.z()};
                                 out.append(d);
                               }
                               return out;
                             })
      .def(
          "sample",
          [](const TransferPlan& p, double step) {
            constexpr double MAX_POINTS = 1e6;
            if (!std::isfinite(step) || step <= 0.0)
              throw py::value_error(fmt::format(
                  "TransferPlan.sample: step must be a positive number of seconds, got {}", step));
            if (p.duration / step > MAX_POINTS)
              throw py::value_error(
                  fmt::format("TransferPlan.sample: step {} s gives more than {:.0f} points over {} s", step,
                              MAX_POINTS, p.duration));
            std::vector<double> ts, xs;
            for (double t = p.t_start; t <= p.t_end() + 1e-9; t += step) {
              const auto x = p.position(t);
              ts.push_back(t);
              xs.insert(xs.end(), {x.x(), x.y(), x.z()});
            }
            py::array_t<double> pos({static_cast<py::ssize_t>(ts.size()), static_cast<py::ssize_t>(3)});
            std::copy(xs.begin(), xs.end(), pos.mutable_data());
            return py::make_tuple(py::array_t<double>(ts.size(), ts.data()), pos);
          },
          py::arg("step") = 60.0, "Positions [km] along the plan every `step` seconds: (t, xyz).");
}

void bind_env(py::module_& m) {
  py::class_<PyEnv>(m, "Env")
      .def(py::init<const py::object&, const std::string&, std::uint64_t>(), py::arg("config") = py::none(),
           py::arg("preset") = "paper", py::arg("seed") = 0)
      .def("reset", &PyEnv::reset, py::arg("seed") = py::none(), py::arg("options") = py::none())
      .def("step", &PyEnv::step, py::arg("action"))
      .def("action_masks", &PyEnv::masks)
      .def("observation", &PyEnv::obs)
      .def_property_readonly("n_actions", [](PyEnv& e) { return e.env().n_actions(); })
      .def_property_readonly("obs_size", [](PyEnv& e) { return e.env().obs_size(); })
      .def_property_readonly("n_debris", [](PyEnv& e) { return e.env().n_debris(); })
      .def("trace", &PyEnv::trace)
      .def("mission_string", [](PyEnv& e) { return e.env().log().mission_string(); })
      .def("clone", [](PyEnv& e) { return PyEnv(e.env()); })
      .def(
          "transfer", [](PyEnv& e, int j) { return e.env().transfer(j); }, py::arg("j"))
      .def("state", &PyEnv::state)
      .def("debris_table", &PyEnv::debris_table)
      .def("action_label", [](PyEnv& e, int a) { return e.env().action_label(a); })
      .def("executed_plans", [](PyEnv& e) { return e.env().log().executed; })
      .def("config_toml", [](PyEnv& e) { return config_to_toml(e.env().config()); });
}

void bind_vector_env(py::module_& m) {
  py::class_<VectorEnv>(m, "VectorEnv")
      .def(py::init([](int num_envs, const py::object& config, const std::string& p, std::uint64_t seed,
                       int threads) {
             return std::make_unique<VectorEnv>(num_envs, resolve_config(config, p), seed, threads);
           }),
           py::arg("num_envs"), py::arg("config") = py::none(), py::arg("preset") = "paper",
           py::arg("seed") = 0, py::arg("threads") = 1)
      .def("reset",
           [](VectorEnv& v) {
             v.reset();
             return py::array_t<float>({v.num_envs(), v.obs_size()}, v.observations());
           })
      .def("step",
           [](VectorEnv& v, const py::array& raw) {
             // integers only, one per environment, in range: no silent casts, wraps or flattening
             if (raw.ndim() != 1 || raw.size() != v.num_envs())
               throw py::value_error(fmt::format(
                   "VectorEnv.step: need a 1-D array of {} actions, got shape {}", v.num_envs(),
                   py::str(
                       py::tuple(py::cast(std::vector<py::ssize_t>(raw.shape(), raw.shape() + raw.ndim()))))
                       .cast<std::string>()));
             const char kind = raw.dtype().kind();
             if (kind != 'i' && kind != 'u')
               throw py::type_error(fmt::format("VectorEnv.step: actions must be integers, got dtype {}",
                                                py::str(raw.dtype()).cast<std::string>()));
             const auto wide = py::array_t<long long, py::array::c_style | py::array::forcecast>::ensure(raw);
             std::vector<int> actions(v.num_envs());
             for (int i = 0; i < v.num_envs(); ++i) {
               const long long a = wide.at(i);
               if (a < 0 || a >= v.n_actions())
                 throw py::value_error(fmt::format(
                     "VectorEnv.step: action {} of environment {} is outside [0, {})", a, i, v.n_actions()));
               actions[i] = static_cast<int>(a);
             }
             v.step(actions.data());
             const int n = v.num_envs();
             py::array_t<bool> term(n), trunc(n);
             for (int i = 0; i < n; ++i) {
               term.mutable_data()[i] = v.terminated()[i];
               trunc.mutable_data()[i] = v.truncated()[i];
             }
             return py::make_tuple(py::array_t<float>({n, v.obs_size()}, v.observations()),
                                   py::array_t<float>(n, v.rewards()), term, trunc);
           })
      .def("action_masks",
           [](VectorEnv& v) {
             py::array_t<bool> a({v.num_envs(), v.n_actions()});
             for (py::ssize_t k = 0; k < a.size(); ++k) a.mutable_data()[k] = v.masks()[k] != 0;
             return a;
           })
      .def_property_readonly("num_envs", &VectorEnv::num_envs)
      .def_property_readonly("obs_size", &VectorEnv::obs_size)
      .def_property_readonly("n_actions", &VectorEnv::n_actions);
}

}  // namespace
