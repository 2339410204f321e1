// A sample lost on the wire is sent again within 0.25 s, a quarter of
// envsim's action deadline (1 s), with the writers' and readers' QoS of tag::dds (WriterQos,
// ReaderQos): heartbeats every 5 ms, NACKs of a sample ignored for 5 ms
// after it is sent, heartbeats and NACKs answered at once.  Two participants of this process on loopback UDP, with
// intraprocess delivery off so every sample crosses the transport; the
// writer's is Fast DDS's test transport, which here drops the first
// transmission of each sample.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <thread>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/test_UDPv4TransportDescriptor.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>

#include "common/dds/dds.h"
#include "envelopePubSubTypes.h"

namespace tag::dds {
namespace {

namespace fdds = eprosima::fastdds::dds;
namespace rtps = eprosima::fastdds::rtps;
using Clock = std::chrono::steady_clock;
using eprosima::fastrtps::types::ReturnCode_t;

constexpr auto kActionDeadline = std::chrono::milliseconds(250);  // a quarter of envsim's --action-timeout

// The writer id of a DATA submessage (the filter sees the message at the
// submessage's header): its last byte, the entity kind, has the two top bits
// clear for user entities (builtin ones: 0xC2, 0xC3).
bool IsUserData(const eprosima::fastrtps::rtps::CDRMessage_t& msg) {
  const uint32_t kind_at = msg.pos + 4 /*header*/ + 4 /*flags, octets to QoS*/ + 4 /*reader*/ + 3;
  return kind_at < msg.length && (msg.buffer[kind_at] & 0xC0) == 0;
}

fdds::DomainParticipantQos LoopbackQos(std::shared_ptr<rtps::TransportDescriptorInterface> t) {
  fdds::DomainParticipantQos q;
  q.transport().use_builtin_transports = false;
  q.transport().user_transports.push_back(std::move(t));
  eprosima::fastrtps::rtps::Locator_t peer;
  eprosima::fastrtps::rtps::IPLocator::setIPv4(peer, "127.0.0.1");
  q.wire_protocol().builtin.initialPeersList.push_back(peer);
  return q;
}

class DdsRepairTest : public ::testing::Test {
 protected:
  void SetUp() override {
    eprosima::fastrtps::LibrarySettingsAttributes library;
    library.intraprocess_delivery = eprosima::fastrtps::INTRAPROCESS_OFF;
    eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings(library);

    auto dropping = std::make_shared<rtps::test_UDPv4TransportDescriptor>();
    dropping->interfaceWhiteList = {"127.0.0.1"};
    dropping->drop_data_messages_filter_ = [this](eprosima::fastrtps::rtps::CDRMessage_t& msg) {
      if (!IsUserData(msg) || !drop_next_.exchange(false)) return false;
      ++dropped_;
      return true;
    };
    auto plain = std::make_shared<rtps::UDPv4TransportDescriptor>();
    plain->interfaceWhiteList = {"127.0.0.1"};

    auto* factory = fdds::DomainParticipantFactory::get_instance();
    const int domain = static_cast<int>(getpid() % 200) + 20;
    sender_ = factory->create_participant(domain, LoopbackQos(dropping));
    receiver_ = factory->create_participant(domain, LoopbackQos(plain));
    ASSERT_TRUE(sender_ && receiver_);
    const std::string topic = "tag/test/repair/" + std::to_string(getpid());
    fdds::TypeSupport type(new tag::wire::EnvelopePubSubType());
    ASSERT_EQ(type.register_type(sender_), ReturnCode_t::RETCODE_OK);
    ASSERT_EQ(type.register_type(receiver_), ReturnCode_t::RETCODE_OK);
    fdds::Topic* out = sender_->create_topic(topic, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    fdds::Topic* in = receiver_->create_topic(topic, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    writer_ = sender_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT)
                  ->create_datawriter(out, WriterQos(QosKind::kStream, 0.5));
    reader_ = receiver_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT)
                  ->create_datareader(in, ReaderQos(QosKind::kStream, 0.5));
    ASSERT_TRUE(writer_ && reader_);
    // Both ends: a reader drops samples of a writer it has not discovered yet.
    const auto until = Clock::now() + std::chrono::seconds(10);
    fdds::PublicationMatchedStatus publication;
    fdds::SubscriptionMatchedStatus subscription;
    while (Clock::now() < until) {
      writer_->get_publication_matched_status(publication);
      reader_->get_subscription_matched_status(subscription);
      if (publication.current_count > 0 && subscription.current_count > 0) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    ASSERT_GT(publication.current_count, 0);
    ASSERT_GT(subscription.current_count, 0);
  }
  void TearDown() override {
    for (auto* p : {sender_, receiver_}) {
      if (!p) continue;
      p->delete_contained_entities();
      fdds::DomainParticipantFactory::get_instance()->delete_participant(p);
    }
  }

  // Waits up to `limit` for a sample; its seq, or 0.
  uint64_t TakeWithin(std::chrono::milliseconds limit) {
    const auto until = Clock::now() + limit;
    tag::wire::Envelope e;
    fdds::SampleInfo info;
    while (Clock::now() < until) {
      if (reader_->take_next_sample(&e, &info) == ReturnCode_t::RETCODE_OK && info.valid_data)
        return e.seq();
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    return 0;
  }

  std::atomic<bool> drop_next_{false};
  std::atomic<int> dropped_{0};
  fdds::DomainParticipant* sender_ = nullptr;
  fdds::DomainParticipant* receiver_ = nullptr;
  fdds::DataWriter* writer_ = nullptr;
  fdds::DataReader* reader_ = nullptr;
};

TEST_F(DdsRepairTest, ALostSampleArrivesWithinTheActionDeadline) {
  // The control: a sample that is not dropped arrives at once.
  tag::wire::Envelope e;
  e.seq(100);
  ASSERT_TRUE(writer_->write(&e));
  ASSERT_EQ(TakeWithin(std::chrono::seconds(2)), 100u);
  ASSERT_EQ(dropped_.load(), 0);

  Clock::duration slowest{};
  for (uint64_t seq = 1; seq <= 5; ++seq) {
    drop_next_ = true;
    e.seq(seq);
    const auto sent = Clock::now();
    ASSERT_TRUE(writer_->write(&e));
    ASSERT_EQ(TakeWithin(std::chrono::seconds(2)), seq) << "sample " << seq << " never arrived";
    slowest = std::max(slowest, Clock::now() - sent);
    ASSERT_EQ(dropped_.load(), static_cast<int>(seq)) << "the first transmission went through";
  }
  const auto slowest_ms = std::chrono::duration_cast<std::chrono::milliseconds>(slowest).count();
  std::printf("slowest of 5 repairs: %lld ms\n", static_cast<long long>(slowest_ms));  // NOLINT
  EXPECT_LT(slowest, kActionDeadline) << "slowest repair " << slowest_ms << " ms";
}

}  // namespace
}  // namespace tag::dds
