// The kessler Python module: numpy arrays in and out, angles in radians, km and s.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "bindings.hpp"
#include "kessler/astro/elements.hpp"
#include "kessler/astro/lambert.hpp"
#include "kessler/astro/maneuvers.hpp"
#include "kessler/astro/propagate.hpp"
#include "kessler/astro/tle.hpp"

namespace py = pybind11;
using namespace kessler::astro;

namespace {
Vec3 to_vec3(const py::array_t<double, py::array::c_style | py::array::forcecast>& a, const char* fn,
             const char* name) {
  if (a.size() != 3)
    throw py::value_error(std::string(fn) + ": " + name + " must have 3 elements, got " +
                          std::to_string(a.size()));
  const double* p = a.data();
  return Vec3(p[0], p[1], p[2]);
}
py::array_t<double> to_np(const Vec3& v) {
  py::array_t<double> a(3);
  auto m = a.mutable_unchecked<1>();
  for (int k = 0; k < 3; ++k) m(k) = v[k];
  return a;
}
}  // namespace

static void bind_astro(py::module_& m) {
  m.attr("MU_EARTH") = MU_EARTH;
  m.attr("R_EARTH") = R_EARTH;
  py::class_<Elements>(m, "Elements")
      .def(py::init<>())
      .def_readwrite("a", &Elements::a)
      .def_readwrite("e", &Elements::e)
      .def_readwrite("i", &Elements::i)
      .def_readwrite("raan", &Elements::raan)
      .def_readwrite("argp", &Elements::argp)
      .def_readwrite("nu", &Elements::nu)
      .def("__repr__", [](const Elements& e) {
        return "Elements(a=" + std::to_string(e.a) + ", e=" + std::to_string(e.e) +
               ", i=" + std::to_string(e.i) + ", raan=" + std::to_string(e.raan) +
               ", argp=" + std::to_string(e.argp) + ", nu=" + std::to_string(e.nu) + ")";
      });
  m.def(
      "coe_to_rv",
      [](double a, double e, double i, double raan, double argp, double nu, double mu) {
        const State s = coe_to_rv(Elements{a, e, i, raan, argp, nu}, mu);
        return py::make_tuple(to_np(s.r), to_np(s.v));
      },
      py::arg("a"), py::arg("e"), py::arg("i"), py::arg("raan"), py::arg("argp"), py::arg("nu"),
      py::arg("mu") = MU_EARTH, "Classical elements [km, rad] to (r [km], v [km/s]).");
  m.def(
      "rv_to_coe",
      [](py::array_t<double, py::array::c_style | py::array::forcecast> r,
         py::array_t<double, py::array::c_style | py::array::forcecast> v,
         double mu) { return rv_to_coe(to_vec3(r, "rv_to_coe", "r"), to_vec3(v, "rv_to_coe", "v"), mu); },
      py::arg("r"), py::arg("v"), py::arg("mu") = MU_EARTH, "State vector to classical elements.");
  m.def(
      "propagate",
      [](py::array_t<double, py::array::c_style | py::array::forcecast> r,
         py::array_t<double, py::array::c_style | py::array::forcecast> v, double dt, double mu) {
        const auto p = propagate(to_vec3(r, "propagate", "r"), to_vec3(v, "propagate", "v"), dt, mu);
        return py::make_tuple(to_np(p.r), to_np(p.v));
      },
      py::arg("r"), py::arg("v"), py::arg("dt"), py::arg("mu") = MU_EARTH,
      "Two-body propagation by universal variables.");
  py::class_<HohmannResult>(m, "HohmannResult")
      .def_readonly("dv1", &HohmannResult::dv1)
      .def_readonly("dv2", &HohmannResult::dv2)
      .def_readonly("dv_total", &HohmannResult::dv_total)
      .def_readonly("tof", &HohmannResult::tof)
      .def_readonly("a_transfer", &HohmannResult::a_transfer);
  m.def("hohmann", &hohmann, py::arg("r1"), py::arg("r2"), py::arg("mu") = MU_EARTH);
  py::class_<HohmannPlaneChangeResult>(m, "HohmannPlaneChangeResult")
      .def_readonly("dv1", &HohmannPlaneChangeResult::dv1)
      .def_readonly("dv2", &HohmannPlaneChangeResult::dv2)
      .def_readonly("dv_total", &HohmannPlaneChangeResult::dv_total)
      .def_readonly("tof", &HohmannPlaneChangeResult::tof)
      .def_readonly("dtheta1", &HohmannPlaneChangeResult::dtheta1)
      .def_readonly("a_transfer", &HohmannPlaneChangeResult::a_transfer);
  m.def("hohmann_plane_change", &hohmann_plane_change, py::arg("r1"), py::arg("r2"), py::arg("dtheta"),
        py::arg("mu") = MU_EARTH);
  m.def("plane_change_dv", &plane_change_dv, py::arg("v"), py::arg("dtheta"));
  py::class_<PhasingResult>(m, "PhasingResult")
      .def_readonly("a", &PhasingResult::a)
      .def_readonly("dv_total", &PhasingResult::dv_total)
      .def_readonly("tof", &PhasingResult::tof)
      .def_readonly("period", &PhasingResult::period)
      .def_readonly("other_apsis", &PhasingResult::other_apsis);
  m.def("phasing", &phasing, py::arg("r"), py::arg("lead"), py::arg("k"), py::arg("catch_up") = true,
        py::arg("mu") = MU_EARTH);
  py::class_<LambertSolution>(m, "LambertSolution")
      .def_property_readonly("v1", [](const LambertSolution& s) { return to_np(s.v1); })
      .def_property_readonly("v2", [](const LambertSolution& s) { return to_np(s.v2); })
      .def_readonly("revs", &LambertSolution::revs)
      .def_readonly("branch", &LambertSolution::branch)
      .def_readonly("converged", &LambertSolution::converged)
      .def_readonly("iterations", &LambertSolution::iterations)
      .def_readonly("x", &LambertSolution::x);
  m.def(
      "lambert",
      [](py::array_t<double, py::array::c_style | py::array::forcecast> r1,
         py::array_t<double, py::array::c_style | py::array::forcecast> r2, double tof, double mu,
         bool prograde, int max_revs) {
        return lambert(to_vec3(r1, "lambert", "r1"), to_vec3(r2, "lambert", "r2"), tof, mu, prograde,
                       max_revs);
      },
      py::arg("r1"), py::arg("r2"), py::arg("tof"), py::arg("mu") = MU_EARTH, py::arg("prograde") = true,
      py::arg("max_revs") = 0, "Lambert's problem (Izzo 2015): every solution up to max_revs revolutions.");
}

static void bind_tle(py::module_& m) {
  py::class_<MeanElements>(m, "MeanElements")
      .def_readonly("a", &MeanElements::a)
      .def_readonly("e", &MeanElements::e)
      .def_readonly("i", &MeanElements::i)
      .def_readonly("raan", &MeanElements::raan)
      .def_readonly("argp", &MeanElements::argp)
      .def_readonly("mean_anomaly", &MeanElements::mean_anomaly)
      .def_readonly("mean_motion", &MeanElements::mean_motion);
  py::class_<Tle>(m, "Tle")
      .def_readonly("name", &Tle::name)
      .def_readonly("norad_id", &Tle::norad_id)
      .def_readonly("epoch_jd", &Tle::epoch_jd)
      .def_readonly("epoch_iso", &Tle::epoch_iso)
      .def_readonly("elements", &Tle::elements)
      .def_readonly("line_number", &Tle::line_number)
      .def("__repr__", [](const Tle& t) {
        return "Tle(" + t.name + ", norad_id=" + std::to_string(t.norad_id) + ", epoch=" + t.epoch_iso + ")";
      });
  py::register_exception<TleError>(m, "TleError", PyExc_ValueError);
  m.def(
      "load", [](const std::string& path, bool skip_invalid) { return load_tle(path, skip_invalid).records; },
      py::arg("path"), py::arg("skip_invalid") = false,
      "Read a TLE file (3-line or 2-line, LF or CRLF). A bad record raises TleError naming the line.");
  m.def(
      "parse",
      [](const std::string& text, bool skip_invalid) {
        return parse_tle(text, "<string>", skip_invalid).records;
      },
      py::arg("text"), py::arg("skip_invalid") = false);
}

PYBIND11_MODULE(_core, m) {
  m.doc() = "Kessler: multi-debris rendezvous planning (C++ core)";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const std::domain_error& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const std::invalid_argument& e) { PyErr_SetString(PyExc_ValueError, e.what()); }
  });
  auto astro = m.def_submodule("astro", "Astrodynamics: elements, propagation, manoeuvres, Lambert");
  bind_astro(astro);
  auto tle = m.def_submodule("tle", "Two-line element sets");
  bind_tle(tle);
  kessler_py::bind_mission(m);
}
