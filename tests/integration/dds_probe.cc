// dds_probe: a participant for security tests, in a process of its own (the
// Fast DDS XML profile registry is per process).
//   dds_probe --profile F --domain D --listen S          count policy/observation samples for S s
//   dds_probe --profile F --domain D --publish-policy S  try to publish weights for S s
// Prints one result line.  The weights it publishes are a valid PolicyBlob of
// the actors' architecture (K_U = 4) with version 1000000000: an actor that
// adopted them would say "runs policy version 1000000000".
#include <CLI/CLI.hpp>
#include <cstdio>
#include <thread>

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
  CLI11_PARSE(app, argc, argv);
  tag::dds::DdsContext dds;
  if (tag::Status s = dds.Init(domain, profile, "tag-probe"); !s.ok()) {
    std::printf("probe: participant refused: %s\n", s.message().c_str());
    return 0;
  }
  using namespace std::chrono;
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
