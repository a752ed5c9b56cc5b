# Native kernels of flexjoint: the controller step and the plant step against Pinocchio's C++ library.
# Built by scripts/setup.sh with plain CMake (not colcon: see COLCON_IGNORE) into the venv's site-packages.
# Pinocchio comes from the `pin` wheel's cmeel prefix WITHOUT find_package(pinocchio): its CMake config asks
# for urdfdom_headers' config, which no wheel ships (see docs/design.md, "Compiled kernels").
cmake_minimum_required(VERSION 3.18)
project(flexjoint_kernels LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(Python 3.10 COMPONENTS Interpreter Development.Module REQUIRED)
if(NOT CMEEL_PREFIX)
  message(FATAL_ERROR "pass -DCMEEL_PREFIX=<site-packages>/cmeel.prefix (the pin wheel's prefix)")
endif()
if(NOT NANOBIND_CMAKE_DIR)
  execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
                  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE NANOBIND_CMAKE_DIR)
endif()
list(APPEND CMAKE_PREFIX_PATH "${NANOBIND_CMAKE_DIR}")
find_package(nanobind CONFIG REQUIRED)

# the arithmetic must equal the Python reference's: no fast-math, no fused multiply-add contraction
set(FJK_FLAGS -O2 -fno-fast-math -ffp-contract=off -Wall -Wextra -Wno-unused-parameter)

# Pinocchio is compiled in one translation unit only (robot.cpp); the rest sees plain Eigen.
nanobind_add_module(flexjoint_kernels NB_STATIC
  src/module.cpp src/robot.cpp src/maps.cpp src/trajectory.cpp src/command_generator.cpp
  src/linear.cpp src/controller.cpp src/plant.cpp)
target_include_directories(flexjoint_kernels SYSTEM PRIVATE
  "${CMEEL_PREFIX}/include" "${CMEEL_PREFIX}/include/eigen3")
target_compile_definitions(flexjoint_kernels PRIVATE
  PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS
  BOOST_MPL_LIMIT_LIST_SIZE=30 BOOST_MPL_LIMIT_VECTOR_SIZE=30 EIGEN_MPL2_ONLY)
target_compile_options(flexjoint_kernels PRIVATE ${FJK_FLAGS})
target_link_directories(flexjoint_kernels PRIVATE "${CMEEL_PREFIX}/lib")
target_link_libraries(flexjoint_kernels PRIVATE pinocchio_default)
set_target_properties(flexjoint_kernels PROPERTIES
  BUILD_RPATH "${CMEEL_PREFIX}/lib" INSTALL_RPATH "${CMEEL_PREFIX}/lib")
install(TARGETS flexjoint_kernels LIBRARY DESTINATION .)
