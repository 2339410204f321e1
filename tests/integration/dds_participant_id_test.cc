// Shared-memory participants claim fresh participant ids (common/dds/dds.cc),
// on a real participant.  A binary of its own: Fast DDS keeps the first
// profiles file a process loads, and the other DDS tests load local.xml.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <memory>
#include <string>

#include "common/dds/dds.h"

namespace tag::dds {
namespace {

TEST(DdsParticipantIdTest, SharedMemoryTakesAnIdNoKilledProcessLeftAndGivesItBackOnExit) {
  // Ids are claimed lowest first; a claim a process left (SIGKILLed) and an
  // id whose shared-memory port file is there are both skipped; a clean
  // exit gives its id back.
  const std::string shm = std::string(TAG_SOURCE_DIR) + "/deploy/qos/local_shm.xml";
  // A domain nothing else uses now: none of its ports or claims in /dev/shm.
  const auto port_file = [](int domain, int id) {
    return "/dev/shm/fastrtps_port" + std::to_string(7410 + 250 * domain + 2 * id);
  };
  const auto claim_file = [](int domain, int id) {
    return "/dev/shm/tag-participant-d" + std::to_string(domain) + "-" + std::to_string(id);
  };
  int domain = -1;
  for (int d = 60 + static_cast<int>(getpid() % 100); domain < 0 && d < 230; ++d) {
    bool used = false;
    for (int id = 0; id < 120 && !used; ++id)
      used = access(port_file(d, id).c_str(), F_OK) == 0 || access(claim_file(d, id).c_str(), F_OK) == 0;
    if (!used) domain = d;
  }
  ASSERT_GE(domain, 0) << "no unused DDS domain";
  const auto claim = [&](int id) { return claim_file(domain, id); };
  const std::string port2 = port_file(domain, 2);
  auto a = std::make_unique<DdsContext>(), b = std::make_unique<DdsContext>();
  ASSERT_TRUE(a->Init(domain, shm, "tag-test-a").ok());
  ASSERT_TRUE(b->Init(domain, shm, "tag-test-b").ok());
  EXPECT_EQ(a->claimed_participant_id(), 0);
  EXPECT_EQ(b->claimed_participant_id(), 1);
  EXPECT_EQ(access(claim(0).c_str(), F_OK), 0);
  a.reset();  // a clean exit
  EXPECT_NE(access(claim(0).c_str(), F_OK), 0) << "id 0 not given back";
  {
    FILE* left = fopen(claim(0).c_str(), "w");  // what a SIGKILLed process leaves
    ASSERT_NE(left, nullptr);
    fclose(left);
    FILE* port = fopen(port2.c_str(), "w");  // a port of id 2 some process left
    ASSERT_NE(port, nullptr);
    fclose(port);
  }
  DdsContext c;
  ASSERT_TRUE(c.Init(domain, shm, "tag-test-c").ok());
  EXPECT_EQ(c.claimed_participant_id(), 3);  // not 0 (left claimed), 1 (b's), 2 (its port)
  unlink(port2.c_str());
  unlink(claim(0).c_str());
}

}  // namespace
}  // namespace tag::dds
