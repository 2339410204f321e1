# learn_core: the learning core (LibTorch, no DDS, nothing of the
# simulator: it reads the rollout contract, common/rollout), in rooms:
#   nets/   the LibTorch pieces both algorithms use: the actor and critic
#           networks, FlatAdam, checkpoint parts; and the hand-written
#           forward/backward of MAPPO's default networks (eigen_backprop)
#   mappo/  the MAPPO update: GAE, the rollout it consumes, its settings
#   qmix/   the QMIX baseline: mixer, replay, learner
# <torch/torch.h> is included only through nets/networks.h.
tag_cc_library(NAME learn_core
  HDRS nets/networks.h nets/flat_adam.h nets/checkpoint_archive.h nets/eigen_backprop.h
       mappo/gae.h mappo/mappo_config.h mappo/rollout.h mappo/mappo.h mappo/worker_lane.h
       qmix/qmix_config.h qmix/qmix.h
  SRCS nets/networks.cc nets/flat_adam.cc nets/eigen_backprop.cc
       mappo/gae.cc mappo/mappo_config.cc mappo/rollout.cc mappo/mappo.cc
       qmix/qmix_config.cc qmix/qmix.cc
  DEPS tag::common tag::rollout tag::policy Eigen3::Eigen ${CMAKE_DL_LIBS} ${TORCH_LIBRARIES})
target_compile_options(tag_learn_core PUBLIC ${TORCH_CXX_FLAGS})

# learn: a training run on the core.  run/: the sessions' interface, the
# MAPPO and QMIX sessions, the run folder's bookkeeping, checkpoint files,
# the in-process trainer and the critic test (these two run the simulator
# in-process, so this room still links envsim_core).
tag_cc_library(NAME learn
  HDRS run/checkpoint_files.h run/run_book.h run/run_fence.h run/session.h run/qmix_session.h run/trainer.h
       run/critic_test.h
  SRCS run/checkpoint_files.cc run/run_book.cc run/run_fence.cc run/session.cc run/qmix_session.cc run/trainer.cc
       run/critic_test.cc
  DEPS tag::learn_core tag::envsim_core)

# tools/: the two front ends, `tag_learn` (in-process) and `learner` (the
# DDS service), and the training flags they share.
# deploy/configs/learner/presets.yaml is compiled in (the study plans read
# the same file), re-embedded whenever it changes.
set(TAG_PRESETS_FILE ${PROJECT_SOURCE_DIR}/deploy/configs/learner/presets.yaml)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${TAG_PRESETS_FILE})
file(READ ${TAG_PRESETS_FILE} TAG_PRESETS_YAML)
configure_file(tools/presets_yaml.cc.in ${CMAKE_CURRENT_BINARY_DIR}/presets_yaml.cc @ONLY)
tag_cc_library(NAME training_flags
  HDRS tools/training_flags.h
  SRCS tools/training_flags.cc ${CMAKE_CURRENT_BINARY_DIR}/presets_yaml.cc
  DEPS tag::learn CLI11::CLI11 yaml-cpp)
tag_cc_binary(NAME learn_cli OUTPUT_NAME tag_learn SRCS tools/learn_main.cc
  DEPS tag::learn tag::training_flags)

# node/: the learning core wired to DDS topics (the learner service).
tag_cc_library(NAME learner_node
  HDRS node/learner_node.h
  SRCS node/learner_node.cc
  DEPS tag::learn tag::rollout_codec tag::dds)
tag_cc_binary(NAME learner_cli OUTPUT_NAME learner SRCS tools/learner_main.cc
  DEPS tag::learner_node tag::training_flags)
