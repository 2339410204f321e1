// tagenv._core: the simulator (envsim_core) and the actor policy
// (common/policy) for Python.  Thin on purpose: every rule (seeds, phases,
// observations, metrics, action choice) is the C++ libraries'; the Python
// side (tagenv/) builds the PettingZoo and vector APIs on these classes.
// No DDS and no LibTorch here (CTest library_layering checks it).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/action_choice.h"
#include "common/agent_interface.h"
#include "common/policy.h"
#include "common/seeds.h"
#include "services/envsim/env/network_env.h"
#include "services/envsim/env/sim_config.h"
#include "services/envsim/python/batched_env.h"
#include "services/envsim/run/controllers.h"
#include "services/envsim/run/run_record.h"

namespace py = pybind11;
using namespace tag;
using namespace tag::envsim;

namespace {

template <class T>
T ValueOrRaise(StatusOr<T> s) {
  if (!s.ok()) throw py::value_error(s.status().message());
  return std::move(*s);
}

template <class T>
py::array_t<T> Copy(const T* data, std::vector<py::ssize_t> shape) {
  py::array_t<T> out(shape);
  std::copy(data, data + out.size(), out.mutable_data());
  return out;
}

MobilityPhase PhaseOrRaise(const std::string& name) { return ValueOrRaise(ParsePhase(name)); }

py::dict MetricsDict(const SlotMetrics& m) {
  py::dict d;
  d["coverage"] = m.coverage;
  d["jain"] = m.jain;
  d["handoffs"] = m.handoffs;
  d["energy_efficiency_bps_per_w"] = m.energy_efficiency_bps_per_w;
  d["sum_rate_bps"] = m.sum_rate_bps;
  d["min_rate_bps"] = m.min_rate_bps;
  d["total_power_w"] = m.total_power_w;
  d["reward"] = m.reward;
  d["alive_uavs"] = m.alive_uavs;
  return d;
}

// A metrics.csv row's metric columns (run/run_record.h).
py::dict EpisodeDict(const rollout::EpisodeRow& r) {
  py::dict d;
  d["episode"] = r.episode;
  d["reward"] = r.reward;
  d["coverage"] = r.coverage;
  d["jain"] = r.jain;
  d["handoffs"] = r.handoffs;
  d["energy_efficiency_bps_per_w"] = r.energy_efficiency_bps_per_w;
  d["sum_rate_bps"] = r.sum_rate_bps;
  d["min_rate_bps"] = r.min_rate_bps;
  d["alive_uavs_end"] = r.alive_uavs_end;
  d["slots"] = r.slots;
  d["separations"] = r.separations;
  d["uav_distance_m"] = r.uav_distance_m;
  return d;
}

// One environment and its episode's running sums (the ParallelEnv's core).
struct Env {
  explicit Env(const SimConfig& cfg) : env(cfg) {}
  UavNetworkEnv env;
  EpisodeAccumulator acc;
};

// Where everything is after the last slot (for render()): the GBS and UAV
// positions (m), who is alive, the users and their serving nodes, the area
// and the main lobe's half-beamwidth (a UAV's footprint: z tan(theta_B)).
py::dict MapDict(const Env& e) {
  const UavNetworkEnv& env = e.env;
  const SimConfig& cfg = env.config();
  const int K = env.spec().num_agents;
  py::array_t<double> uav_xyz_m({K, 3});
  py::array_t<bool> alive(K);
  for (int k = 0; k < K; ++k) {
    for (int i = 0; i < 3; ++i) uav_xyz_m.mutable_at(k, i) = env.uavs()[k].pos_m[i];
    alive.mutable_at(k) = env.UavAlive(k);
  }
  const UserPositions& users = env.users();
  const int M = users.size();
  py::array_t<double> users_xy_m({M, 2});
  py::array_t<int> serving(M);
  const std::vector<int>& nodes = env.serving_nodes();
  for (int m = 0; m < M; ++m) {
    users_xy_m.mutable_at(m, 0) = users.x_m[m];
    users_xy_m.mutable_at(m, 1) = users.y_m[m];
    serving.mutable_at(m) = m < static_cast<int>(nodes.size()) ? nodes[m] : -1;  // -1: before any slot
  }
  py::dict d;
  d["area_size_m"] = cfg.area.size_m;
  d["gbs_xy_m"] = py::make_tuple(cfg.gbs.x_m, cfg.gbs.y_m);
  d["uav_xyz_m"] = uav_xyz_m;
  d["alive"] = alive;
  d["users_xy_m"] = users_xy_m;
  d["serving_node"] = serving;
  d["half_beamwidth_deg"] = cfg.uav.half_beamwidth_deg;
  return d;
}

std::vector<int> ActionsOrRaise(const py::array_t<int64_t, py::array::c_style | py::array::forcecast>& a,
                                int k_u) {
  if (a.ndim() != 1 || a.shape(0) != k_u)
    throw py::value_error("actions must be " + std::to_string(k_u) + " integers, one per UAV");
  std::vector<int> out(k_u);
  for (int k = 0; k < k_u; ++k) {
    const int64_t v = a.at(k);
    if (v < 0 || v >= kNumActions)
      throw py::value_error("action " + std::to_string(v) + " of uav_" + std::to_string(k) +
                            " is not an action (0.." + std::to_string(kNumActions - 1) + ")");
    out[k] = static_cast<int>(v);
  }
  return out;
}

py::array_t<int32_t> ToArray(const std::vector<int>& v) {
  py::array_t<int32_t> out(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), out.mutable_data());
  return out;
}

py::array_t<bool> BoolArray(const std::vector<uint8_t>& v, int rows, int cols) {
  py::array_t<bool> out({rows, cols});
  std::copy(v.begin(), v.end(), out.mutable_data());
  return out;
}

// The batch's arrays in one call (one crossing into C++ a step).
py::tuple BatchArrays(const BatchedEnv& b) {
  const int n = b.num_envs(), k_u = b.spec().num_agents;
  return py::make_tuple(Copy(b.observations().data(), {n, k_u, b.spec().obs_dim}),
                        Copy(b.rewards().data(), {n}), BoolArray(b.alive(), n, k_u),
                        Copy(b.states().data(), {n, b.spec().state_dim}),
                        Copy(b.metrics().data(), {n, static_cast<int>(kNumBatchMetrics)}),
                        Copy(b.episodes().data(), {n}));
}

// The module's constants: the action space, the phases, scenarios and
// batch metrics by name.
void DefineConstants(py::module_& m) {
  m.attr("num_actions") = kNumActions;
  m.attr("hover_action") = kHoverAction;
  m.attr("phases") = std::vector<std::string>{"standard", "merging", "evacuation"};
  m.attr("scenarios") = ScenarioNames();
  std::vector<std::string> metric_names;
  for (int i = 0; i < kNumBatchMetrics; ++i) metric_names.push_back(BatchMetricName(i));
  m.attr("metric_names") = metric_names;
}

// Config and what reads it: loading, seeds, phases, the observation layout.
void DefineConfig(py::module_& m) {
  py::class_<SimConfig>(m, "Config", "A validated simulator configuration (SimConfig)")
      .def_readonly("scenario", &SimConfig::scenario)
      .def_property_readonly("num_agents", [](const SimConfig& c) { return c.uav.count; })
      .def_property_readonly("num_users", [](const SimConfig& c) { return c.users.count; })
      .def_property_readonly("episode_slots", [](const SimConfig& c) { return c.episode.slots; })
      .def_property_readonly("recover_after_slots",
                             [](const SimConfig& c) { return c.failure.recover_after_slots; })
      .def_property_readonly("area_size_m", [](const SimConfig& c) { return c.area.size_m; })
      .def_property_readonly("max_altitude_m", [](const SimConfig& c) { return c.uav.max_altitude_m; })
      .def_property_readonly("obs_dim", [](const SimConfig& c) { return ObservationLayout::Size(c.uav.count); })
      .def_property_readonly("state_dim", [](const SimConfig& c) { return rollout::GlobalStateLayout::Size(c.uav.count); })
      .def("yaml", &SimConfigToYaml, "the configuration as config.yaml holds it");

  m.def("load_config",
        [](const std::string& scenario, const std::string& path, const std::vector<std::string>& sets) {
          return ValueOrRaise(LoadSimConfig(path, sets, scenario));
        },
        py::arg("scenario") = "", py::arg("path") = "", py::arg("sets") = std::vector<std::string>{},
        "LoadSimConfig: a scenario preset, a YAML file over it, then key=value settings");
  m.def("episode_seed", &EpisodeSeed, py::arg("run_seed"), py::arg("episode"),
        "the seed of episode n of a run (common/seeds.h)");
  m.def("phase_for_episode",
        [](int64_t episode, const SimConfig& c) { return PhaseName(PhaseForEpisode(episode, c.phase)); },
        py::arg("episode"), py::arg("config"));
  m.def("observation_layout", [](int num_agents) {
    py::dict d;
    d["self"] = ObservationLayout::kSelf;
    d["gbs"] = ObservationLayout::kGbs;
    d["neighbours"] = ObservationLayout::kNeighbours;
    d["neighbour_size"] = ObservationLayout::kNeighbourSize;
    d["grid"] = ObservationLayout::Grid(num_agents);
    d["served"] = ObservationLayout::Served(num_agents);
    d["size"] = ObservationLayout::Size(num_agents);
    return d;
  });
}

// Env: one environment with its episode's sums (the PettingZoo env's core).
void DefineEnv(py::module_& m) {
  py::class_<Env>(m, "Env", "One environment (UavNetworkEnv) with its episode's sums")
      .def(py::init<const SimConfig&>(), py::arg("config"))
      .def("reset",
           [](Env& e, uint64_t seed, const std::string& phase) {
             e.env.Reset(seed, PhaseOrRaise(phase));
             e.acc = EpisodeAccumulator();
           },
           py::arg("seed"), py::arg("phase") = "standard")
      .def("step",
           [](Env& e, const py::array_t<int64_t, py::array::c_style | py::array::forcecast>& a) {
             if (e.env.IsDone()) throw py::value_error("the episode has ended; reset first");
             const StepResult r = e.env.Step(ActionsOrRaise(a, e.env.spec().num_agents));
             e.acc.Add(r);
             py::dict d = MetricsDict(r.metrics);
             d["slot"] = r.slot;
             d["separations"] = r.separations;
             return d;
           },
           py::arg("actions"), "one slot; returns the slot's metrics")
      .def("observations",
           [](const Env& e) {
             const rollout::EnvSpec& s = e.env.spec();
             py::array_t<float> out({s.num_agents, s.obs_dim});
             e.env.Observations(out.mutable_data());
             return out;
           })
      .def("state",
           [](const Env& e) {
             py::array_t<float> out(e.env.spec().state_dim);
             e.env.GlobalState(out.mutable_data());
             return out;
           })
      .def("alive",
           [](const Env& e) {
             py::array_t<bool> out(e.env.spec().num_agents);
             for (int k = 0; k < e.env.spec().num_agents; ++k) out.mutable_at(k) = e.env.UavAlive(k);
             return out;
           })
      .def("map", &MapDict, "where everything is now: for render()")
      .def("episode_metrics", [](const Env& e) { return EpisodeDict(e.acc.Finish()); },
           "the metrics.csv row of the slots so far")
      .def("fail_uav", [](Env& e, int k) {
             if (k < 0 || k >= e.env.spec().num_agents) throw py::value_error("no UAV " + std::to_string(k));
             e.env.FailUav(k);
           })
      .def_property_readonly("slot", [](const Env& e) { return e.env.slot(); })
      .def_property_readonly("done", [](const Env& e) { return e.env.IsDone(); })
      .def_property_readonly("planned_failure", [](const Env& e) {
        return py::make_tuple(e.env.planned_failure_agent(), e.env.planned_failure_slot());
      });
}

// The built-in controllers (kmeans, hover, random, policy).
void DefineControllers(py::module_& m) {
  py::class_<Controller>(m, "Controller", "A built-in controller (kmeans, hover, random, policy)")
      .def_property_readonly("name", &Controller::name)
      .def("reset", [](Controller& c, const Env& e, uint64_t run_seed, int64_t episode) {
             c.Reset(e.env, run_seed, episode);
           }, py::arg("env"), py::arg("run_seed"), py::arg("episode"))
      .def("act", [](Controller& c, const Env& e) {
        std::vector<int> actions;
        c.Act(e.env, actions);
        return ToArray(actions);
      }, py::arg("env"));
  m.def("make_controller",
        [](const std::string& name) { return ValueOrRaise(MakeController(name)); }, py::arg("name"));
}

// A trained policy file, as an actor runs it.
void DefinePolicy(py::module_& m) {
  py::class_<ActorPolicy>(m, "Policy", "A trained policy file (policy.tagw), as an actor runs it")
      .def(py::init([](const std::string& path, const SimConfig& cfg, const std::string& arch, int hidden) {
             rollout::EnvSpec spec;
             spec.num_agents = cfg.uav.count;
             spec.obs_dim = ObservationLayout::Size(cfg.uav.count);
             return ActorPolicy(ValueOrRaise(ReadPolicyFile(path, spec, arch, hidden)));
           }),
           py::arg("path"), py::arg("config"), py::arg("arch") = "mlp", py::arg("hidden") = 64)
      .def_property_readonly("version", &ActorPolicy::version)
      .def_property_readonly("obs_dim", &ActorPolicy::obs_dim)
      .def_property_readonly("architecture", [](const ActorPolicy& p) { return p.weights().arch.Name(); })
      .def("log_probs",
           [](const ActorPolicy& p, const py::array_t<float, py::array::c_style | py::array::forcecast>& obs) {
             if (obs.ndim() != 2 || obs.shape(1) != p.obs_dim())
               throw py::value_error("observations must be [n, " + std::to_string(p.obs_dim()) + "]");
             const int n = static_cast<int>(obs.shape(0));
             py::array_t<float> out({n, p.num_actions()});
             p.LogProbsBatch(obs.data(), n, out.mutable_data());
             return out;
           }, py::arg("observations"))
      .def("act",
           [](const ActorPolicy& p, const py::array_t<float, py::array::c_style | py::array::forcecast>& obs,
              const std::string& mode, uint64_t run_seed, uint64_t episode, uint32_t slot) {
             if (obs.ndim() != 2 || obs.shape(1) != p.obs_dim())
               throw py::value_error("observations must be [n, " + std::to_string(p.obs_dim()) + "]");
             if (mode != "greedy" && mode != "sample")
               throw py::value_error("mode must be greedy or sample, not '" + mode + "'");
             const int n = static_cast<int>(obs.shape(0));
             std::vector<float> lp(static_cast<size_t>(n) * p.num_actions());
             p.LogProbsBatch(obs.data(), n, lp.data());
             std::vector<int> actions(n);
             for (int k = 0; k < n; ++k)
               actions[k] = ChooseAction(p, &lp[static_cast<size_t>(k) * p.num_actions()],
                                         mode == "greedy" ? ChoiceMode::kGreedy : ChoiceMode::kSample, 0.0,
                                         ChoiceKey{run_seed, episode, slot, static_cast<uint32_t>(k)})
                                .action;
             return ToArray(actions);
           },
           py::arg("observations"), py::arg("mode") = "greedy", py::arg("run_seed") = 0,
           py::arg("episode") = 0, py::arg("slot") = 0,
           "actions of n agents: the most probable (greedy), or drawn as an actor draws "
           "(ChoiceRandom of run seed, episode, slot, agent)");
}

// BatchedEnv: N environments stepped in C++ (the Gymnasium vector env's core).
void DefineBatchedEnv(py::module_& m) {
  py::class_<BatchedEnv>(m, "BatchedEnv", "N environments stepped in C++ (services/envsim/python/batched_env.h)")
      .def(py::init([](const SimConfig& cfg, int num_envs, uint64_t seed, int num_threads, const std::string& phase) {
             if (num_envs < 1) throw py::value_error("num_envs must be at least 1");
             if (num_threads < 1) throw py::value_error("num_threads must be at least 1");
             std::optional<MobilityPhase> fixed;
             if (phase != "schedule") fixed = PhaseOrRaise(phase);
             return std::make_unique<BatchedEnv>(cfg, num_envs, seed, num_threads, fixed);
           }),
           py::arg("config"), py::arg("num_envs"), py::arg("seed"), py::arg("num_threads") = 1,
           py::arg("phase") = "schedule")
      .def("reset",
           [](BatchedEnv& b) {
             std::string error;
             if (!b.Reset(&error)) throw std::runtime_error(error);
           },
           "back to batch 0; RuntimeError if another call of this env is running")
      .def("step",
           [](BatchedEnv& b, const py::array_t<int32_t, py::array::c_style | py::array::forcecast>& a) {
             const int n = b.num_envs(), k_u = b.spec().num_agents;
             if (a.ndim() != 2 || a.shape(0) != n || a.shape(1) != k_u)
               throw py::value_error("actions must be an [" + std::to_string(n) + ", " + std::to_string(k_u) +
                                     "] integer array");
             std::string error;
             bool ok, busy = false;
             {
               py::gil_scoped_release release;
               ok = b.Step(a.data(), &error, &busy);
             }
             if (busy) throw std::runtime_error(error);
             if (!ok) throw py::value_error(error);
             return BatchArrays(b);
           }, py::arg("actions"),
           "one slot of every env; returns (observations, rewards, alive, states, metrics, episodes)")
      .def("arrays", &BatchArrays, "(observations, rewards, alive, states, metrics, episodes) now")
      .def_property_readonly("num_envs", &BatchedEnv::num_envs)
      .def_property_readonly("num_threads", &BatchedEnv::num_threads)
      .def_property_readonly("slot", &BatchedEnv::slot)
      .def_property_readonly("batch_ended", &BatchedEnv::batch_ended)
      .def("final_observations", [](const BatchedEnv& b) {
        return Copy(b.final_observations().data(), {b.num_envs(), b.spec().num_agents, b.spec().obs_dim});
      })
      .def("final_states", [](const BatchedEnv& b) {
        return Copy(b.final_states().data(), {b.num_envs(), b.spec().state_dim});
      })
      .def("final_alive", [](const BatchedEnv& b) {
        return BoolArray(b.final_alive(), b.num_envs(), b.spec().num_agents);
      })
      .def("final_metrics", [](const BatchedEnv& b) {
        return Copy(b.final_metrics().data(), {b.num_envs(), static_cast<int>(kNumBatchMetrics)});
      })
      .def("finished_episodes", [](const BatchedEnv& b) {
        py::list out;
        for (const rollout::EpisodeRow& r : b.finished_episodes()) out.append(EpisodeDict(r));
        return out;
      });
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "The TAG-MAPPO network simulator (envsim_core) and actor policy, from C++";
  DefineConstants(m);
  DefineConfig(m);
  DefineEnv(m);
  DefineControllers(m);
  DefinePolicy(m);
  DefineBatchedEnv(m);
}
