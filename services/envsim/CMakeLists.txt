# The envsim service, in rooms:
#   model/  the physics of one slot: channel, antennas, propulsion, SINR and
#           association, user mobility, UAV kinematics, the random streams
#   env/    the environment built on it: configuration, UavNetworkEnv and
#           VectorEnv, observations and global state, slot snapshots
#   run/    running whole episodes: the built-in controllers (K-Means, hover,
#           random, a trained policy), the baseline runner, run folders
#   node/   the DDS service: EnvSimNode and the live view's fleet frame
#   tools/  the two mains: `envsim` (no DDS) and `envsim_node`
#
# envsim_core (model/, env/, run/): the simulator as a pure library (Eigen,
# yaml-cpp, nlohmann-json and common, incl. the Eigen policy): no DDS, no
# protobuf, no LibTorch (CTest library_layering checks these three).  The
# DDS node wraps it in a thin main.
tag_cc_library(NAME envsim_core
  HDRS env/sim_config.h env/network_env.h env/vector_env.h env/capture_state.h env/snapshot.h
       run/controllers.h run/run_record.h run/baseline_runner.h
       model/channel_model.h model/channel_kernel.h model/propulsion_model.h model/slot_evaluator.h
       model/user_mobility.h model/uav_kinematics.h model/random.h model/vector_clones.h
  SRCS env/sim_config.cc env/network_env.cc env/vector_env.cc env/capture_state.cc env/snapshot.cc
       run/controllers.cc run/run_record.cc run/baseline_runner.cc
       model/channel_model.cc model/channel_kernel.cc model/propulsion_model.cc model/slot_evaluator.cc
       model/user_mobility.cc model/uav_kinematics.cc model/random.cc
  DEPS tag::common tag::rollout tag::policy Eigen3::Eigen nlohmann_json::nlohmann_json)

if(NOT TAG_PYTHON_ONLY)
  tag_cc_binary(NAME envsim SRCS tools/envsim_main.cc DEPS tag::envsim_core CLI11::CLI11)
endif()

# The channel kernel alone is built with -ffast-math so GCC vectorises its
# exp/asin/log through glibc's libmvec (see model/channel_kernel.h).  Its
# AVX-512 clone uses 512-bit vectors (GCC's generic tuning stops at 256):
# eight doubles a call, 25 % off a slot on a Zen 5 (README, Benchmarks).
set_source_files_properties(model/channel_kernel.cc PROPERTIES
  COMPILE_OPTIONS "-O3;-ffast-math;-fopenmp-simd;-mprefer-vector-width=512")
# OFF: no AVX-512 clone, so an AVX-512 CPU runs the AVX2 path (to measure it).
option(TAG_AVX512_CLONES "Build the simulator's AVX-512 clones (model/vector_clones.h)" ON)
if(NOT TAG_AVX512_CLONES)
  set_property(SOURCE model/channel_kernel.cc model/random.cc APPEND PROPERTY
    COMPILE_DEFINITIONS TAG_NO_AVX512_CLONES)
endif()
# The random engine's loops are integer only: vectorised, the same words.
set_source_files_properties(model/random.cc PROPERTIES
  COMPILE_OPTIONS "-O3;-mprefer-vector-width=512")

# node/: the live view's wire codec (the fleet frame) and the DDS node; the
# rollout step's codec, which envsim and the learner share, is
# common/rollout's.
if(NOT TAG_PYTHON_ONLY)
tag_cc_library(NAME fleet_frame
  HDRS node/fleet_frame.h
  SRCS node/fleet_frame.cc
  DEPS tag::envsim_core tag::messages tag::wire_checks)

tag_cc_library(NAME envsim_node
  HDRS node/envsim_node.h node/slot_deadline.h
  SRCS node/envsim_node.cc
  DEPS tag::envsim_core tag::fleet_frame tag::rollout_codec tag::dds tag::wire_checks)
tag_cc_binary(NAME envsim_node_cli OUTPUT_NAME envsim_node SRCS tools/envsim_node_main.cc
  DEPS tag::envsim_node CLI11::CLI11)

# python/: tagenv, the simulator as a PettingZoo ParallelEnv and a batched
# vector env (pybind11).
endif()

add_subdirectory(python)
