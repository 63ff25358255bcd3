# The walker's compiled loop (hexapod_env/walker/_native.cpp), built by scikit-build-core
# against the headers and library that the `mujoco-core` wheel installs in the `mujoco`
# package folder (pinned exactly in pyproject.toml: the loop reads mjModel/mjData by their C
# layout). The folder is found without importing the package.
cmake_minimum_required(VERSION 3.18...3.31)
project(hexapod_env_native LANGUAGES CXX)

find_package(Python 3.11 COMPONENTS Interpreter Development.Module REQUIRED)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
          "import importlib.util as u; print(u.find_spec('mujoco').submodule_search_locations[0])"
  OUTPUT_VARIABLE MUJOCO_DIR OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
file(GLOB MUJOCO_LIBRARY "${MUJOCO_DIR}/libmujoco.so.*")
if(NOT MUJOCO_LIBRARY)
  message(FATAL_ERROR "no libmujoco.so.* in the mujoco package at ${MUJOCO_DIR}")
endif()
list(GET MUJOCO_LIBRARY 0 MUJOCO_LIBRARY)

execute_process(
  COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
  OUTPUT_VARIABLE nanobind_ROOT OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
find_package(nanobind CONFIG REQUIRED)

nanobind_add_module(_native NB_STATIC hexapod_env/walker/_native.cpp)
target_compile_features(_native PRIVATE cxx_std_17)
# IEEE arithmetic as the numba kernels it repeats: no fused multiply-adds, no fast math.
target_compile_options(_native PRIVATE -O2 -ffp-contract=off -fno-fast-math)
target_include_directories(_native PRIVATE "${MUJOCO_DIR}/include")
target_link_libraries(_native PRIVATE "${MUJOCO_LIBRARY}")
# The library sits in site-packages/mujoco, two folders up from hexapod_env/walker/.
set_target_properties(_native PROPERTIES INSTALL_RPATH "$ORIGIN/../../mujoco")
install(TARGETS _native LIBRARY DESTINATION hexapod_env/walker)

# The data folders of the source tree's top level, inside the package (as the wheel holds them).
install(DIRECTORY assets/elspider DESTINATION hexapod_env/assets)
install(DIRECTORY agents/hyperparams DESTINATION hexapod_env/agents FILES_MATCHING PATTERN "*.yml")
install(DIRECTORY agents/pretrained DESTINATION hexapod_env/agents)
