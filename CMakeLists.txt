cmake_minimum_required(VERSION 3.20)
project(kessler VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(KESSLER_WITH_TORCH "Build the learning library (LibTorch) and the RL strategies" ON)
option(KESSLER_BUILD_TESTS "Build the GoogleTest suite" ON)
option(KESSLER_BUILD_BENCH "Build the Google Benchmark suite" ON)
option(KESSLER_BUILD_PYTHON "Build the Python module" ON)
option(KESSLER_BUILD_RECORDS "Build the measuring programs of docs/results (build/records/) and their smoke tests" ON)
option(KESSLER_FUZZ "Build the libFuzzer targets in fuzz/ (clang; scripts/fuzz.sh)" OFF)
# Open MPI (docs/cluster.md): on when found; every command still runs as one process without mpirun.
find_package(MPI COMPONENTS CXX QUIET)
option(KESSLER_WITH_MPI "Run eval, main, bound, sweep and train over MPI ranks under mpirun / srun" ${MPI_CXX_FOUND})
if(KESSLER_WITH_MPI AND NOT MPI_CXX_FOUND)
  message(FATAL_ERROR "KESSLER_WITH_MPI is on but no MPI was found (Debian: libopenmpi-dev openmpi-bin)")
endif()

find_package(Eigen3 REQUIRED NO_MODULE)
find_package(fmt REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

if(NOT MSVC)
  add_compile_options(-Wall -Wextra -Wno-unused-parameter)
endif()

# ---- core: astrodynamics, mission model, environment, planners, evaluation (no LibTorch) ----
file(GLOB KESSLER_CORE_SOURCES CONFIGURE_DEPENDS
  src/util/*.cpp src/astro/*.cpp src/mission/*.cpp src/env/*.cpp src/plan/*.cpp src/eval/*.cpp)
add_library(kessler_core STATIC ${KESSLER_CORE_SOURCES})
target_include_directories(kessler_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(kessler_core PUBLIC Eigen3::Eigen Threads::Threads PRIVATE fmt::fmt tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json)
target_compile_definitions(kessler_core PUBLIC KESSLER_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
if(KESSLER_WITH_MPI)
  # only src/util/dist.cpp includes <mpi.h>
  set_source_files_properties(src/util/dist.cpp PROPERTIES COMPILE_DEFINITIONS KESSLER_WITH_MPI=1)
  target_link_libraries(kessler_core PRIVATE MPI::MPI_CXX)
endif()

# ---- learning: masked PPO (the only target that links LibTorch) ----
if(KESSLER_WITH_TORCH)
  find_package(Torch REQUIRED)
  file(GLOB KESSLER_LEARN_SOURCES CONFIGURE_DEPENDS src/learn/*.cpp)
  add_library(kessler_learn STATIC ${KESSLER_LEARN_SOURCES})
  target_link_libraries(kessler_learn PUBLIC kessler_core ${TORCH_LIBRARIES} PRIVATE fmt::fmt tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json)
  target_compile_definitions(kessler_learn PUBLIC KESSLER_WITH_TORCH=1)
endif()

# ---- command line ----
file(GLOB KESSLER_APP_SOURCES CONFIGURE_DEPENDS apps/kessler/*.cpp)
add_executable(kessler ${KESSLER_APP_SOURCES})
target_link_libraries(kessler PRIVATE kessler_core CLI11::CLI11 fmt::fmt tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json)
if(KESSLER_WITH_TORCH)
  target_link_libraries(kessler PRIVATE kessler_learn)
endif()

# ---- fuzz targets (libFuzzer): configure with clang++ and -fsanitize=fuzzer-no-link (scripts/fuzz.sh) ----
if(KESSLER_FUZZ)
  foreach(t tle config policy)
    add_executable(fuzz_${t} fuzz/fuzz_${t}.cpp)
    target_link_libraries(fuzz_${t} PRIVATE kessler_core fmt::fmt)
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()

# ---- Python module (against Debian's /usr/bin/python3) ----
if(KESSLER_BUILD_PYTHON)
  if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
  file(GLOB KESSLER_BIND_SOURCES CONFIGURE_DEPENDS python/*.cpp)
  pybind11_add_module(_core MODULE ${KESSLER_BIND_SOURCES})
  target_link_libraries(_core PRIVATE kessler_core fmt::fmt)
  set(KESSLER_PY_DIR ${CMAKE_BINARY_DIR}/python/kessler)
  set_target_properties(_core PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${KESSLER_PY_DIR})
  file(GLOB KESSLER_PY_FILES CONFIGURE_DEPENDS python/kessler/*.py)
  add_custom_target(kessler_py_files ALL
    COMMAND ${CMAKE_COMMAND} -E make_directory ${KESSLER_PY_DIR}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${KESSLER_PY_FILES} ${KESSLER_PY_DIR}
    DEPENDS ${KESSLER_PY_FILES} COMMENT "Staging the kessler Python package")
  add_dependencies(_core kessler_py_files)
endif()

# ---- tests ----
if(KESSLER_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  file(GLOB KESSLER_TEST_SOURCES CONFIGURE_DEPENDS tests/*.cpp)
  add_executable(kessler_tests ${KESSLER_TEST_SOURCES})
  target_link_libraries(kessler_tests PRIVATE kessler_core GTest::gtest GTest::gtest_main fmt::fmt)
  file(GLOB KESSLER_LEARN_TEST_SOURCES CONFIGURE_DEPENDS tests/learn/*.cpp)
  if(KESSLER_WITH_TORCH AND KESSLER_LEARN_TEST_SOURCES)
    add_executable(kessler_learn_tests ${KESSLER_LEARN_TEST_SOURCES})
    target_link_libraries(kessler_learn_tests PRIVATE kessler_learn GTest::gtest GTest::gtest_main fmt::fmt)
  endif()
  include(GoogleTest)
  gtest_discover_tests(kessler_tests DISCOVERY_TIMEOUT 60)
  if(TARGET kessler_learn_tests)
    gtest_discover_tests(kessler_learn_tests DISCOVERY_TIMEOUT 60)
  endif()
  add_test(NAME layering COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/scripts/check_layers.py
           ${CMAKE_CURRENT_SOURCE_DIR})
  if(KESSLER_BUILD_PYTHON)
    add_test(NAME python_tests
      COMMAND ${Python_EXECUTABLE} -m pytest -q ${CMAKE_CURRENT_SOURCE_DIR}/tests/python)
    set_tests_properties(python_tests PROPERTIES
      ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;KESSLER_BIN=$<TARGET_FILE:kessler>")
  endif()
endif()

# ---- record programs ----
# The small measuring programs kept with the records (docs/results/<folder>/<name>.cpp), built as
# build/records/<folder>/<name> so that a change of the core API that breaks one fails the build.
# Each program carries a line "// smoke: ARGS": a CTest test runs it with those arguments from the
# source root (@BUILD@ stands for the build folder) and expects exit status 0.
if(KESSLER_BUILD_RECORDS)
  file(GLOB KESSLER_RECORD_SOURCES CONFIGURE_DEPENDS docs/results/*/*.cpp)
  foreach(src ${KESSLER_RECORD_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    get_filename_component(dir ${src} DIRECTORY)
    get_filename_component(folder ${dir} NAME)
    set(target record_${folder}_${name})
    string(REPLACE "-" "_" target ${target})
    add_executable(${target} ${src})
    target_link_libraries(${target} PRIVATE kessler_core fmt::fmt tomlplusplus::tomlplusplus)
    set_target_properties(${target} PROPERTIES OUTPUT_NAME ${name}
                          RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/records/${folder})
    file(STRINGS ${src} smoke REGEX "^// smoke: ")
    if(NOT smoke)
      message(FATAL_ERROR "${src}: a record program needs a line \"// smoke: ARGS\" (its CTest smoke run)")
    endif()
    if(KESSLER_BUILD_TESTS)
      list(GET smoke 0 smoke)
      string(REGEX REPLACE "^// smoke: " "" smoke "${smoke}")
      string(REPLACE "@BUILD@" "${CMAKE_BINARY_DIR}" smoke "${smoke}")
      separate_arguments(smoke_args UNIX_COMMAND "${smoke}")
      add_test(NAME record.${folder}.${name} COMMAND ${target} ${smoke_args}
               WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
    endif()
  endforeach()
  # The experiments kept as patches (docs/results/<folder>/<name>.patch) must still apply to the tree.
  find_package(Git QUIET)
  file(GLOB KESSLER_RECORD_PATCHES CONFIGURE_DEPENDS docs/results/*/*.patch)
  if(KESSLER_BUILD_TESTS AND GIT_FOUND)
    foreach(patch ${KESSLER_RECORD_PATCHES})
      get_filename_component(name ${patch} NAME_WE)
      get_filename_component(dir ${patch} DIRECTORY)
      get_filename_component(folder ${dir} NAME)
      add_test(NAME record.${folder}.${name}.patch COMMAND ${GIT_EXECUTABLE} apply --check ${patch}
               WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
    endforeach()
  endif()
endif()

# ---- benchmarks ----
if(KESSLER_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  file(GLOB KESSLER_BENCH_SOURCES CONFIGURE_DEPENDS bench/*.cpp)
  add_executable(kessler_bench ${KESSLER_BENCH_SOURCES})
  target_link_libraries(kessler_bench PRIVATE kessler_core benchmark::benchmark)
endif()

message(STATUS "Kessler ${PROJECT_VERSION}: build type ${CMAKE_BUILD_TYPE}, torch ${KESSLER_WITH_TORCH}, "
               "mpi ${KESSLER_WITH_MPI}, tests ${KESSLER_BUILD_TESTS}, bench ${KESSLER_BUILD_BENCH}, python ${KESSLER_BUILD_PYTHON}, "
               "records ${KESSLER_BUILD_RECORDS}")
