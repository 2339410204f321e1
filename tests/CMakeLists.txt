# Unit tests (no DDS, milliseconds), integration tests (real processes),
# reference checks against tests/reference/, and benchmarks.
tag_cc_test(NAME common_test LABELS unit
  SRCS unit/common/config_schema_test.cc
  DEPS tag::common yaml-cpp)

tag_cc_test(NAME policy_test LABELS unit
  SRCS unit/common/policy_test.cc
  DEPS tag::policy)

tag_cc_test(NAME learner_test LABELS unit TIMEOUT 300
  SRCS unit/learner/learner_test.cc unit/learner/qmix_test.cc unit/learner/ablation_test.cc
       unit/learner/eigen_backprop_test.cc unit/learner/critic_variants_test.cc
       unit/learner/presets_test.cc unit/learner/run_fence_test.cc
  DEPS tag::learn tag::training_flags)

tag_cc_test(NAME envsim_test LABELS unit
  SRCS unit/envsim/channel_model_test.cc
       unit/envsim/propulsion_model_test.cc
       unit/envsim/slot_evaluator_test.cc
       unit/envsim/mobility_test.cc
       unit/envsim/kinematics_test.cc
       unit/envsim/network_env_test.cc
       unit/envsim/controllers_test.cc
       unit/envsim/sim_config_test.cc
       unit/envsim/snapshot_test.cc
       unit/envsim/random_test.cc
       unit/envsim/slot_deadline_test.cc
  DEPS tag::envsim_core)

# The C++ evaluator against the independent Python implementation of the spec.
add_test(NAME envsim_evaluate_matches_reference
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/reference/compare_evaluate.py
          $<TARGET_FILE:envsim> 150)
set_tests_properties(envsim_evaluate_matches_reference PROPERTIES LABELS "unit;reference" TIMEOUT 300)

tag_cc_test(NAME envsim_cli_test LABELS integration
  SRCS integration/envsim_cli_test.cc
  DEPS tag::envsim_core)
add_dependencies(envsim_cli_test envsim)

tag_cc_benchmark(NAME envsim_benchmark
  SRCS benchmark/envsim_benchmark.cc
  DEPS tag::envsim_core tag::batched_env)

tag_cc_benchmark(NAME policy_benchmark
  SRCS benchmark/policy_benchmark.cc
  DEPS tag::policy)

tag_cc_benchmark(NAME dds_benchmark
  SRCS benchmark/dds_benchmark.cc
  DEPS tag::dds)
target_compile_definitions(dds_benchmark PRIVATE TAG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Data-sharing delivery needs a bounded, unkeyed type: a benchmark's own.
if(TAG_BUILD_BENCHMARKS)
set(TAG_BENCH_IDL_OUT ${PROJECT_BINARY_DIR}/generated/bench)
file(MAKE_DIRECTORY ${TAG_BENCH_IDL_OUT})
set(TAG_BOUNDED_SRCS
  ${TAG_BENCH_IDL_OUT}/bounded_envelope.cxx ${TAG_BENCH_IDL_OUT}/bounded_envelopePubSubTypes.cxx)
add_custom_command(
  OUTPUT ${TAG_BOUNDED_SRCS}
  COMMAND ${TAG_FASTDDSGEN} -replace -d ${TAG_BENCH_IDL_OUT}
          ${CMAKE_CURRENT_SOURCE_DIR}/benchmark/bounded_envelope.idl
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/benchmark/bounded_envelope.idl
  COMMENT "fastddsgen bounded_envelope.idl"
  VERBATIM)
tag_cc_benchmark(NAME dds_datasharing_benchmark
  SRCS benchmark/dds_datasharing_benchmark.cc ${TAG_BOUNDED_SRCS}
  DEPS fastrtps fastcdr)
target_include_directories(dds_datasharing_benchmark PRIVATE ${TAG_BENCH_IDL_OUT})
target_include_directories(dds_datasharing_benchmark PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(dds_datasharing_benchmark PRIVATE TAG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

tag_cc_benchmark(NAME learner_benchmark
  SRCS benchmark/learner_benchmark.cc
  DEPS tag::learn)

tag_cc_test(NAME dds_helpers_test LABELS integration
  SRCS integration/dds_helpers_test.cc
  DEPS tag::dds)

tag_cc_test(NAME dds_participant_id_test LABELS integration TIMEOUT 60
  SRCS integration/dds_participant_id_test.cc
  DEPS tag::dds)

tag_cc_test(NAME dds_repair_test LABELS integration TIMEOUT 60
  SRCS integration/dds_repair_test.cc
  DEPS tag::dds)

tag_cc_test(NAME thread_id_cache_test LABELS integration TIMEOUT 120
  SRCS integration/thread_id_cache_test.cc
  DEPS tag::dds)
add_executable(thread_id_cache_first_calls integration/thread_id_cache_first_calls.cc)
target_link_libraries(thread_id_cache_first_calls PRIVATE tag::dds Threads::Threads ${CMAKE_DL_LIBS})
set_target_properties(thread_id_cache_first_calls PROPERTIES ENABLE_EXPORTS ON)
add_library(thread_id_cache_slow_ctor MODULE integration/thread_id_cache_slow_ctor.cc)
add_dependencies(thread_id_cache_test thread_id_cache_first_calls thread_id_cache_slow_ctor)
target_compile_definitions(thread_id_cache_test PRIVATE
  THREAD_ID_CACHE_FIRST_CALLS="$<TARGET_FILE:thread_id_cache_first_calls>"
  THREAD_ID_CACHE_SLOW_CTOR="$<TARGET_FILE:thread_id_cache_slow_ctor>")

# Real processes over real DDS (loopback / shared memory only).
tag_cc_test(NAME distributed_test LABELS integration TIMEOUT 400 SERIAL
  SRCS integration/distributed_test.cc
  DEPS tag::dds tag::policy tag::idl nlohmann_json::nlohmann_json Threads::Threads)
add_executable(dds_probe integration/dds_probe.cc)
target_link_libraries(dds_probe PRIVATE tag::dds tag::policy tag::idl CLI11::CLI11)
add_dependencies(distributed_test learner_cli envsim_node_cli actor_cli dds_probe)

# Three hosts from network namespaces the test creates and removes (needs
# root and iproute2): initial peers and Discovery Server, a kill on a host.
add_test(NAME multihost_namespaces
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/system/multihost_test.sh
          ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(multihost_namespaces PROPERTIES LABELS system TIMEOUT 400 RUN_SERIAL TRUE)

# The live view: the Foxglove WebSocket protocol against a real short
# distributed run (python3-websockets client written from the spec).
add_test(NAME monitor_protocol
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/system/monitor_test.py
          ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(monitor_protocol PROPERTIES LABELS system TIMEOUT 400 RUN_SERIAL TRUE)

# The monitor's page in headless chromium (selenium): 4 UAVs, the kill
# button, 3 UAVs, restart; screenshots in Testing/monitor_page/.
add_test(NAME monitor_page
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/system/monitor_page_test.py
          ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/Testing/monitor_page)
set_tests_properties(monitor_page PROPERTIES LABELS system TIMEOUT 400 RUN_SERIAL TRUE)

# The containers for real: the image from deploy/containers/Dockerfile on a
# debootstrapped Debian 12 base (podman; cached within the machine, about
# 10 minutes the first time), the compose topology on a network of its own,
# actor 2 SIGKILLed inside its container, everything it made removed.
add_test(NAME containers_podman
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/system/container_test.py ${PROJECT_SOURCE_DIR})
set_tests_properties(containers_podman PROPERTIES LABELS container TIMEOUT 1800 RUN_SERIAL TRUE)

# The network fault injector (deploy/soak/netbed.py): UDP counted between
# three namespace hosts under cuts (both ways, one way) and loss, each rule
# gone when healed, every namespace gone at the end.
add_test(NAME netbed
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/system/netbed_test.py ${PROJECT_SOURCE_DIR})
set_tests_properties(netbed PROPERTIES LABELS system TIMEOUT 300)

# The service under network faults on six namespace hosts, against the same
# run without them: 5 % loss (equal byte for byte), a cut shorter than the
# liveliness lease (nothing changes), a longer one (the UAV fails, comes back).
add_test(NAME network_faults
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/system/network_faults_test.py
          ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(network_faults PROPERTIES LABELS system TIMEOUT 1500 RUN_SERIAL TRUE)

# The Kubernetes manifests (deploy/kubernetes) played by podman kube play:
# a short run to its end, actor 2's pod deleted mid-run (its UAV fails),
# the liveness probe's script, everything torn down and checked gone.
add_test(NAME kubernetes_podman
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/system/kubernetes_test.py ${PROJECT_SOURCE_DIR})
set_tests_properties(kubernetes_podman PROPERTIES LABELS container TIMEOUT 1800 RUN_SERIAL TRUE)

add_test(NAME deploy_files
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/system/deploy_files_test.py ${PROJECT_SOURCE_DIR})
set_tests_properties(deploy_files PROPERTIES LABELS system TIMEOUT 60)

# The round-trip benchmark command, one short run per variant: it still
# drives the deployment and prints its table (numbers: README, Benchmarks).
add_test(NAME bench_round_trip_smoke
  COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/deploy/bench/bench_round_trip.py --runs 1
          --episodes 16 --envs 16 --bin-dir ${PROJECT_BINARY_DIR}
          --profile ${PROJECT_SOURCE_DIR}/deploy/qos/local.xml)
set_tests_properties(bench_round_trip_smoke PROPERTIES LABELS integration TIMEOUT 300
  PASS_REGULAR_EXPRESSION "batch/none \\| 199 \\|.*normal/none \\| 199 \\|")

# The fault-injection suite: random SIGKILL/SIGTERM of actors, envsim and
# learner, each restarted; the run must complete intact (deploy/soak/fault_soak.py;
# longer soaks: more --kills and --episodes).
set(TAG_SOAK_DIR ${PROJECT_BINARY_DIR}/test_runs/fault_soak)
add_test(NAME fault_injection_soak
  COMMAND bash -c "rm -rf '${TAG_SOAK_DIR}' && /usr/bin/python3 '${PROJECT_SOURCE_DIR}/deploy/soak/fault_soak.py' --kills 12 --episodes 1200 --envs 2 --set episode.slots=100 --min-gap 0.5 --max-gap 1.5 --seed 3 --run-dir '${TAG_SOAK_DIR}'")
set_tests_properties(fault_injection_soak PROPERTIES LABELS integration TIMEOUT 600 RUN_SERIAL TRUE)

# The same with the launcher's supervisor doing the restarts, and SIGSTOP /
# SIGCONT among the signals (the long soak of docs/operations.md, short).
# The episodes: enough for the kills on a fast machine (at 300, CI's run
# was over after 6 of the 8).
set(TAG_SUPERVISED_SOAK_DIR ${PROJECT_BINARY_DIR}/test_runs/soak_supervised)
add_test(NAME fault_soak_supervised
  COMMAND bash -c "rm -rf '${TAG_SUPERVISED_SOAK_DIR}' && /usr/bin/python3 '${PROJECT_SOURCE_DIR}/deploy/soak/fault_soak.py' --kills 8 --episodes 1500 --envs 2 --set episode.slots=100 --min-gap 0.5 --max-gap 1.5 --seed 2 --signals kill,term,stop --supervised --run-dir '${TAG_SUPERVISED_SOAK_DIR}'")
set_tests_properties(fault_soak_supervised PROPERTIES LABELS integration TIMEOUT 600 RUN_SERIAL TRUE)

# libFuzzer targets for every decoder (policy blob, snapshot, config, wire),
# 20 s each; longer: tests/fuzz/run_fuzz.sh build . 600
add_test(NAME fuzz_decoders
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run_fuzz.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR} 20 1234)
set_tests_properties(fuzz_decoders PROPERTIES LABELS fuzz TIMEOUT 900 RUN_SERIAL TRUE)

# The study pipeline: experiments.py on a tiny plan (run, skip, a SIGKILLed
# run resumed, conflicting settings refused, distributed mode), plots.py and
# claims.py on a fixture with known answers.
add_test(NAME experiments_pipeline
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/system/experiments_test.py
          ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(experiments_pipeline PROPERTIES LABELS system TIMEOUT 600 RUN_SERIAL TRUE)

# The local deployment stops on SIGINT and on SIGTERM mid-run within 15 s,
# leaves no process of its domain, and the same command resumes.
add_test(NAME launcher_stop
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/system/launcher_stop_test.py
          ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(launcher_stop PROPERTIES LABELS system TIMEOUT 300 RUN_SERIAL TRUE)

# A trained policy flown over DDS without the learner (run_local.py --policy):
# equal to the in-process evaluation, a killed actor a real failure, a bad
# policy file refused by name.
add_test(NAME evaluation_over_dds
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/system/evaluation_test.py
          ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(evaluation_over_dds PROPERTIES LABELS system TIMEOUT 300 RUN_SERIAL TRUE)

# tagenv (services/envsim/python): PettingZoo's Parallel API contract and
# the batched env's promises; and the numbers of `envsim run` for the same
# seed and actions (hover, random, K-Means, a trained policy).
add_test(NAME tagenv_api
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python/tagenv_api_test.py)
set_tests_properties(tagenv_api PROPERTIES LABELS unit TIMEOUT 300
  ENVIRONMENT PYTHONPATH=${PROJECT_BINARY_DIR}/python)
# tagenv under misuse: concurrent calls refused by name, bad input refused
# with nothing changed, each episode of a batch in its own phase.
add_test(NAME tagenv_misuse
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python/tagenv_misuse_test.py)
set_tests_properties(tagenv_misuse PROPERTIES LABELS unit TIMEOUT 300
  ENVIRONMENT PYTHONPATH=${PROJECT_BINARY_DIR}/python)
add_test(NAME tagenv_matches_envsim
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python/tagenv_parity_test.py
          $<TARGET_FILE:envsim> $<TARGET_FILE:learn_cli>)
set_tests_properties(tagenv_matches_envsim PROPERTIES LABELS integration TIMEOUT 300
  ENVIRONMENT PYTHONPATH=${PROJECT_BINARY_DIR}/python)

# Fleets of 8 and 16 (deploy/configs/fleets) with a quarter of the fleet
# failing every episode: every method trains and runs, the hand count holds.
add_test(NAME fleets_with_several_failures
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/system/fleets_test.py
          ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(fleets_with_several_failures PROPERTIES LABELS system TIMEOUT 300)

# The service at K_U = 16: 4 actor processes SIGKILLed at the slots of an
# in-process run's staggered failures give that run's numbers exactly.
add_test(NAME fleet_service_several_kills
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/system/fleet_service_test.py
          ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(fleet_service_several_kills PROPERTIES LABELS system TIMEOUT 300 RUN_SERIAL TRUE)

# A wedged transport heals: an actor that receives nothing while its
# liveliness is asserted (--deaf-actor) is replaced at envsim's request and
# its UAV never fails; with detection off (the control) it misses every slot.
add_test(NAME wedged_actor_replaced
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/system/wedged_actor_test.py
          ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(wedged_actor_replaced PROPERTIES LABELS system TIMEOUT 300 RUN_SERIAL TRUE)

# The layering rule on the build's own target graph (cmake --graphviz of a
# fresh configuration): the pure libraries reach no DDS and no LibTorch, the
# actor no LibTorch and no simulator; the nodes reaching DDS is its control.
add_test(NAME library_layering
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/system/layering_test.py
          ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/test_runs/layering)
set_tests_properties(library_layering PROPERTIES LABELS system TIMEOUT 120)

# The study's statistics (IQM, probability of improvement, the stratified
# bootstrap) and evaluation helpers against values worked by hand.
# Every committed study plan loads, builds its runs, and its config and
# `set` overrides are taken by the simulator for each of its scenarios.
add_test(NAME study_plans
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/system/plans_test.py
          ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(study_plans PROPERTIES LABELS system TIMEOUT 120)

# The repository stands alone: nothing refers outside it, every relative
# link of its pages resolves (and its #anchor names a heading), no page
# names an issue by number.
add_test(NAME docs_stand_alone
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/system/docs_test.py ${PROJECT_SOURCE_DIR})
set_tests_properties(docs_stand_alone PROPERTIES LABELS system TIMEOUT 60)

# The attribution study's steps on a tiny plan trained here: collect takes
# finished runs only and their exact rows and slot windows, report reads
# them back, select-plan takes the two best trials at the last rung.
add_test(NAME attribution_pipeline
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/system/attribution_test.py
          ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(attribution_pipeline PROPERTIES LABELS system TIMEOUT 300)

# What the README and the docs show works as written: every named command
# answers --help, the main job trains 16 episodes, every documented --set
# and --ppo is taken, every key of docs/model.md exists.
add_test(NAME doc_commands
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/system/doc_commands_test.py
          ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(doc_commands PROPERTIES LABELS system TIMEOUT 300 RUN_SERIAL TRUE)

# pip install . and a wheel, offline, into throwaway venvs; tagenv imported
# and an episode run from outside the source tree (a venv without it: the
# control).
add_test(NAME tagenv_pip_install
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python/tagenv_install_test.py ${PROJECT_SOURCE_DIR})
set_tests_properties(tagenv_pip_install PROPERTIES LABELS system TIMEOUT 900)

add_test(NAME study_stats
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/system/study_stats_test.py ${PROJECT_SOURCE_DIR})
set_tests_properties(study_stats PROPERTIES LABELS system TIMEOUT 60)

# The launcher's supervisor: a SIGKILLed learner or envsim is started again
# and the run equals one without a death byte for byte; past its restart
# budget a process ends the run with an error naming it.
add_test(NAME launcher_supervisor
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/system/supervisor_test.py
          ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(launcher_supervisor PROPERTIES LABELS system TIMEOUT 300 RUN_SERIAL TRUE)

# The example a researcher copies (services/envsim/python/examples) runs:
# two updates of its PyTorch MAPPO on the batched env, a line each.
add_test(NAME tagenv_example
  COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/services/envsim/python/examples/train_mappo.py
          --episodes 16 --envs 8 --seed 1)
set_tests_properties(tagenv_example PROPERTIES LABELS integration TIMEOUT 300
  ENVIRONMENT PYTHONPATH=${PROJECT_BINARY_DIR}/python
  PASS_REGULAR_EXPRESSION "episodes 0-7: coverage [0-9.]+, entropy[^\n]*\nepisodes 8-15: coverage")
