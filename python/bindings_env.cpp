#include "bindings.hpp"
namespace kessler_py {
void bind_mission(pybind11::module_&) {}
}
