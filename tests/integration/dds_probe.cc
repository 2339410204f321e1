// dds_probe: a participant for security tests, in a process of its own (the
// Fast DDS XML profile registry is per process).
//   dds_probe --profile F --domain D --listen S          count policy/observation samples for S s
//   dds_probe --profile F --domain D --publish-policy S  try to publish weights for S s
//   dds_probe --profile F --domain D --capture DIR --listen S
//       write the first message of each kind seen in S s (and the first final
//       rollout step) as DIR/captured_<kind>.bin: the wire fuzzer's kind byte,
//       then the payload (tests/fuzz/wire_fuzz.cc; its seed corpus)
// Prints one result line.  The weights it publishes are a valid PolicyBlob of
// the actors' architecture (K_U = 4) with version 1000000000: an actor that
// adopted them would say "runs policy version 1000000000".
#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <map>
#include <thread>
#include <vector>

#include "common/dds/dds.h"
#include "common/dds/topics.h"
#include "common/policy.h"
#include "messages.pb.h"

int main(int argc, char** argv) {
  CLI::App app{"dds_probe"};
  std::string profile;
  int domain = 0;
  double listen = 0, publish = 0;
  app.add_option("--profile", profile)->required();
  app.add_option("--domain", domain);
  app.add_option("--listen", listen);
  app.add_option("--publish-policy", publish);
  std::string capture;
  app.add_option("--capture", capture);
  CLI11_PARSE(app, argc, argv);
  tag::dds::DdsContext dds;
  if (tag::Status s = dds.Init(domain, profile, "tag-probe"); !s.ok()) {
    std::printf("probe: participant refused: %s\n", s.message().c_str());
    return 0;
  }
  using namespace std::chrono;
  if (!capture.empty()) {
    using tag::dds::QosKind;
    struct Kind {
      const char* name;
      uint8_t fuzz_kind;  // tests/fuzz/wire_fuzz.cc's first byte
      std::unique_ptr<tag::dds::EnvelopeReader> reader;
    };
    std::vector<Kind> kinds;
    kinds.push_back({"rollout", 0, dds.Reader(tag::topics::kRollout, QosKind::kStream)});
    kinds.push_back({"observations", 1, dds.Reader(tag::topics::ObservationTopic(0), QosKind::kStream)});
    kinds.push_back({"actions", 2, dds.Reader(tag::topics::kActions, QosKind::kStream)});
    kinds.push_back({"policy", 3, dds.Reader(tag::topics::kPolicy, QosKind::kLatched)});
    kinds.push_back({"control", 4, dds.Reader(tag::topics::kControl, QosKind::kLatched)});
    kinds.push_back({"fleet", 5, dds.Reader(tag::topics::kMonitor, QosKind::kSnapshot)});
    std::map<std::string, std::string> files;  // name -> bytes
    const auto end = steady_clock::now() + duration<double>(listen);
    while (steady_clock::now() < end) {
      for (Kind& k : kinds) {
        auto s = k.reader ? k.reader->Take(milliseconds(2)) : std::nullopt;
        if (!s || s->schema_version != tag::dds::kSchemaVersion) continue;
        std::string name = k.name;
        if (name == "rollout") {
          tag::msg::RolloutStep step;
          if (step.ParseFromString(s->payload) && step.final()) name = "rollout_final";
        }
        if (!files.count(name)) files[name] = std::string(1, static_cast<char>(k.fuzz_kind)) + s->payload;
      }
    }
    for (const auto& [name, bytes] : files)
      std::ofstream(capture + "/captured_" + name + ".bin", std::ios::binary) << bytes;
    std::printf("probe: captured %zu kinds\n", files.size());
    return 0;
  }
  if (listen > 0) {
    auto policy = dds.Reader(tag::topics::kPolicy, tag::dds::QosKind::kLatched);
    auto obs = dds.Reader(tag::topics::ObservationTopic(0), tag::dds::QosKind::kStream);
    if (!policy || !obs) {
      std::printf("probe: readers refused\n");
      return 0;
    }
    int samples = 0;
    const auto end = steady_clock::now() + duration<double>(listen);
    while (steady_clock::now() < end) {
      if (policy->Take(milliseconds(10))) ++samples;
      if (obs->Take(milliseconds(10))) ++samples;
    }
    std::printf("probe: received %d samples\n", samples);
  } else if (publish > 0) {
    auto w = dds.Writer(tag::topics::kPolicy, tag::dds::QosKind::kLatched);
    if (!w) {
      std::printf("probe: policy writer refused\n");
      return 0;
    }
    tag::PolicyWeights weights;
    weights.arch = tag::PolicyArch::Mlp(40, 11);
    weights.version = 1000000000;
    for (const auto& [rows, cols] : weights.arch.LayerShapes()) {
      weights.weight.push_back(Eigen::MatrixXf::Zero(rows, cols));
      weights.bias.push_back(Eigen::VectorXf::Zero(rows));
    }
    tag::msg::Policy p;
    p.set_version(weights.version);
    p.set_blob(tag::EncodePolicyBlob(weights));
    int max_matched = 0;
    const auto end = steady_clock::now() + duration<double>(publish);
    while (steady_clock::now() < end) {
      w->Write(0, p);
      max_matched = std::max(max_matched, w->Matched());
      std::this_thread::sleep_for(milliseconds(50));
    }
    std::printf("probe: policy writer created, matched at most %d readers\n", max_matched);
  }
  return 0;
}
