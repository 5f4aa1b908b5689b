#pragma once
#include <pybind11/pybind11.h>
namespace kessler_py {
// Environment, scenario and evaluation bindings (bindings_env.cpp).
void bind_mission(pybind11::module_& m);
}  // namespace kessler_py
