# The compiled planning engine, built by scikit-build-core on `pip install` (pyproject.toml).
cmake_minimum_required(VERSION 3.18)
project(agv_planner_engine LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)
find_package(Threads REQUIRED)

pybind11_add_module(_engine MODULE bindings.cpp exact.cpp sipp.cpp table.cpp)
target_compile_options(_engine PRIVATE -Wall -Wextra)
target_link_libraries(_engine PRIVATE Threads::Threads)
install(TARGETS _engine DESTINATION app/core)
