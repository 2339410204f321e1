# envsim_core: the simulator as a pure library (Eigen, yaml-cpp, nlohmann-json
# and common (incl. the Eigen policy) only: no DDS, no protobuf, no LibTorch, no threads), unit-tested
# and benchmarked alone.  The DDS node wraps it in a thin main.
tag_cc_library(NAME envsim_core
  HDRS sim_config.h network_env.h vector_env.h step_record.h controllers.h snapshot.h run_record.h
       baseline_runner.h
       model/channel_model.h model/channel_kernel.h model/propulsion_model.h model/slot_evaluator.h
       model/user_mobility.h model/uav_kinematics.h model/random.h
  SRCS sim_config.cc network_env.cc vector_env.cc step_record.cc controllers.cc snapshot.cc run_record.cc
       baseline_runner.cc
       model/channel_model.cc model/channel_kernel.cc model/propulsion_model.cc model/slot_evaluator.cc
       model/user_mobility.cc model/uav_kinematics.cc model/random.cc
  DEPS tag::common tag::policy Eigen3::Eigen nlohmann_json::nlohmann_json)

tag_cc_binary(NAME envsim SRCS tools/envsim_main.cc DEPS tag::envsim_core CLI11::CLI11)

# The channel kernel alone is built with -ffast-math so GCC vectorises its
# exp/asin/log through glibc's libmvec (see model/channel_kernel.h).  Its
# AVX-512 clone uses 512-bit vectors (GCC's generic tuning stops at 256):
# eight doubles a call, 25 % off a slot on a Zen 5 (README, Benchmarks).
set_source_files_properties(model/channel_kernel.cc PROPERTIES
  COMPILE_OPTIONS "-O3;-ffast-math;-fopenmp-simd;-mprefer-vector-width=512")
# The random engine's loops are integer only: vectorised, the same words.
set_source_files_properties(model/random.cc PROPERTIES
  COMPILE_OPTIONS "-O3;-mprefer-vector-width=512")

# The envsim's wire codecs: the rollout fragment (envsim and learner share
# it) and the live view's fleet frame.
tag_cc_library(NAME rollout_codec
  HDRS rollout_codec.h fleet_frame.h
  SRCS rollout_codec.cc fleet_frame.cc
  DEPS tag::envsim_core tag::idl)

# envsim_node: the simulator wired to DDS topics.
tag_cc_library(NAME envsim_node
  HDRS envsim_node.h
  SRCS envsim_node.cc
  DEPS tag::envsim_core tag::rollout_codec tag::dds tag::wire_checks)
tag_cc_binary(NAME envsim_node_cli OUTPUT_NAME envsim_node SRCS tools/envsim_node_main.cc
  DEPS tag::envsim_node CLI11::CLI11)
