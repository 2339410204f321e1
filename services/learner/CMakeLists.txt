# learn: the learning core (LibTorch, no DDS): networks, GAE, the MAPPO
# update, QMIX, and the in-process trainers.  <torch/torch.h> is included only by
# networks.h's users: networks.cc, mappo.cc, trainer.cc and the tests.
tag_cc_library(NAME learn
  HDRS gae.h mappo_config.h rollout.h networks.h flat_adam.h mappo.h checkpoint_files.h checkpoint_archive.h run_book.h session.h
       trainer.h qmix_config.h qmix.h qmix_session.h
  SRCS gae.cc mappo_config.cc rollout.cc networks.cc flat_adam.cc mappo.cc checkpoint_files.cc run_book.cc
       session.cc trainer.cc qmix_config.cc qmix.cc qmix_session.cc
  DEPS tag::common tag::policy tag::envsim_core ${TORCH_LIBRARIES})
target_compile_options(tag_learn PUBLIC ${TORCH_CXX_FLAGS})

tag_cc_binary(NAME learn_cli OUTPUT_NAME tag_learn SRCS tools/learn_main.cc DEPS tag::learn CLI11::CLI11)

# learner_node: the learning core wired to DDS topics.
tag_cc_library(NAME learner_node
  HDRS learner_node.h
  SRCS learner_node.cc
  DEPS tag::learn tag::rollout_codec tag::dds)
tag_cc_binary(NAME learner_cli OUTPUT_NAME learner SRCS tools/learner_main.cc
  DEPS tag::learner_node CLI11::CLI11)
