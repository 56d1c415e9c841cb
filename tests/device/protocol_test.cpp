#include "angioforce/device/protocol.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

using namespace af::proto;

namespace {

std::vector<std::uint8_t> motion_frame(std::uint16_t seq, double ins, double rot) {
  std::uint8_t f[kMaxFrame];
  Motion m;
  m.device_time_us = 1000u * seq;
  m.insertion = ins;
  m.rotation = rot;
  m.buttons = 1;
  const std::size_t n = encode_motion(m, seq, f);
  return {f, f + n};
}

struct Collected {
  std::vector<Motion> motion;
  std::vector<std::uint16_t> seq;
};

void feed(FrameDecoder& d, const std::vector<std::uint8_t>& bytes, Collected& c,
          std::size_t chunk = 1000000) {
  for (std::size_t i = 0; i < bytes.size(); i += chunk) {
    const std::size_t n = std::min(chunk, bytes.size() - i);
    d.push(bytes.data() + i, n, [&](const Frame& f) {
      Motion m;
      if (f.type == MsgType::kMotion && parse_motion(f.payload, m)) {
        c.motion.push_back(m);
        c.seq.push_back(f.sequence);
      }
    });
  }
}

}  // namespace

TEST(Crc16, MatchesTheCcittFalseCheckValue) {
  // the catalogue check value of CRC-16/CCITT-FALSE (CRC-16/IBM-3740)
  const char* s = "123456789";
  EXPECT_EQ(crc16(reinterpret_cast<const std::uint8_t*>(s), 9), 0x29B1);
}

TEST(Frame, HeartbeatIsTheDocumentedTenBytes) {
  // docs/protocol.md's worked example: heartbeat with sequence 0x0102
  std::uint8_t f[kMaxFrame];
  const std::size_t n = encode_heartbeat(0x0102, f);
  ASSERT_EQ(n, 10u);
  const std::uint8_t expect_head[] = {0xA5, 0x5A, 0x01, 0x30, 0x00, 0x00, 0x02, 0x01};
  EXPECT_EQ(std::memcmp(f, expect_head, 8), 0);
  const std::uint16_t crc = crc16(f + 2, 6);
  EXPECT_EQ(f[8], crc & 0xFF);
  EXPECT_EQ(f[9], crc >> 8);
}

TEST(Frame, MotionRoundTripsExactly) {
  FrameDecoder d;
  Collected c;
  const double ins = 0.123456789012345, rot = -1.5e-7;
  feed(d, motion_frame(7, ins, rot), c);
  ASSERT_EQ(c.motion.size(), 1u);
  EXPECT_EQ(c.seq[0], 7);
  EXPECT_EQ(c.motion[0].insertion, ins);  // binary64 on the wire: bit exact
  EXPECT_EQ(c.motion[0].rotation, rot);
  EXPECT_EQ(c.motion[0].device_time_us, 7000u);
  EXPECT_EQ(c.motion[0].buttons, 1);
  EXPECT_EQ(d.stats().frames_ok, 1u);
  EXPECT_EQ(d.stats().frames_dropped(), 0u);
}

TEST(Frame, AllMessagesRoundTrip) {
  std::uint8_t f[kMaxFrame];
  FrameDecoder d;
  std::vector<MsgType> types;
  Hello h;
  std::strcpy(h.name.data(), "dev");
  h.max_force = 4;
  h.max_torque = 0.02;
  h.insertion_max = 1;
  Force fc{9, 0.25, -0.001, kForceClamped};
  Fault fl{static_cast<std::uint16_t>(FaultCode::kNeedHello), 3};
  std::vector<std::uint8_t> bytes;
  auto add = [&](std::size_t n) { bytes.insert(bytes.end(), f, f + n); };
  add(encode_hello(h, 1, f));
  add(encode_hello_ack(HelloAck{4000, 50}, 2, f));
  add(encode_force(fc, 3, f));
  add(encode_fault(fl, 4, f));
  add(encode_heartbeat(5, f));
  Hello h2;
  Force fc2;
  Fault fl2;
  HelloAck a2;
  d.push(bytes.data(), bytes.size(), [&](const Frame& fr) {
    types.push_back(fr.type);
    if (fr.type == MsgType::kHello) {
      EXPECT_TRUE(parse_hello(fr.payload, h2));
    }
    if (fr.type == MsgType::kForce) {
      EXPECT_TRUE(parse_force(fr.payload, fc2));
    }
    if (fr.type == MsgType::kFault) {
      EXPECT_TRUE(parse_fault(fr.payload, fl2));
    }
    if (fr.type == MsgType::kHelloAck) {
      EXPECT_TRUE(parse_hello_ack(fr.payload, a2));
    }
  });
  ASSERT_EQ(types.size(), 5u);
  EXPECT_STREQ(h2.name.data(), "dev");
  EXPECT_EQ(h2.max_force, 4);
  EXPECT_EQ(fc2.answered_sequence, 9);
  EXPECT_EQ(fc2.force, 0.25);
  EXPECT_EQ(fc2.flags, kForceClamped);
  EXPECT_EQ(fl2.detail, 3);
  EXPECT_EQ(a2.rate_hz, 4000u);
}

TEST(Decoder, ResynchronizesAfterGarbageAndCountsTheSkippedBytes) {
  std::vector<std::uint8_t> bytes = {0x00, 0x11, 0xA5, 0x22, 0x5A, 0x33};  // 6 garbage bytes
  const auto f1 = motion_frame(1, 0.01, 0.0);
  bytes.insert(bytes.end(), f1.begin(), f1.end());
  for (int i = 0; i < 5; ++i) bytes.push_back(static_cast<std::uint8_t>(0x10 * i));
  const auto f2 = motion_frame(2, 0.02, 0.0);
  bytes.insert(bytes.end(), f2.begin(), f2.end());
  for (std::size_t chunk : {std::size_t{1}, std::size_t{3}, std::size_t{1000}}) {
    FrameDecoder d;
    Collected c;
    feed(d, bytes, c, chunk);
    ASSERT_EQ(c.motion.size(), 2u) << "chunk " << chunk;
    EXPECT_EQ(c.motion[1].insertion, 0.02);
    EXPECT_EQ(d.stats().bytes_skipped, 11u) << "chunk " << chunk;
  }
}

TEST(Decoder, DropsAWrongChecksumAndKeepsTheNextFrame) {
  auto bad = motion_frame(1, 0.01, 0.0);
  bad.back() ^= 0xFF;
  const auto good = motion_frame(2, 0.02, 0.0);
  bad.insert(bad.end(), good.begin(), good.end());
  FrameDecoder d;
  Collected c;
  feed(d, bad, c);
  ASSERT_EQ(c.motion.size(), 1u);
  EXPECT_EQ(c.seq[0], 2);
  EXPECT_EQ(d.stats().bad_crc, 1u);
}

TEST(Decoder, DropsATruncatedFrameFollowedByAGoodOne) {
  auto cut = motion_frame(1, 0.01, 0.0);
  cut.resize(cut.size() / 2);
  const auto good = motion_frame(2, 0.02, 0.0);
  cut.insert(cut.end(), good.begin(), good.end());
  FrameDecoder d;
  Collected c;
  feed(d, cut, c, 4);
  ASSERT_EQ(c.motion.size(), 1u);
  EXPECT_EQ(c.seq[0], 2);
  EXPECT_EQ(d.stats().bad_crc, 1u);
}

TEST(Decoder, CountsWrongVersionUnknownTypeAndBadLength) {
  std::vector<std::uint8_t> bytes;
  // wrong version, valid CRC
  auto v = motion_frame(1, 0.01, 0.0);
  v[2] = 2;
  const std::uint16_t c1 = crc16(v.data() + 2, v.size() - 4);
  v[v.size() - 2] = c1 & 0xFF;
  v[v.size() - 1] = c1 >> 8;
  bytes.insert(bytes.end(), v.begin(), v.end());
  // unknown type 0x77 with an empty payload
  std::uint8_t f[kMaxFrame];
  std::size_t n = encode_frame(static_cast<MsgType>(0x77), 2, {}, f);
  bytes.insert(bytes.end(), f, f + n);
  // a motion type with a 3-byte payload
  const std::uint8_t p3[3] = {1, 2, 3};
  n = encode_frame(MsgType::kMotion, 3, p3, f);
  bytes.insert(bytes.end(), f, f + n);
  // a declared length beyond kMaxPayload
  const std::uint8_t huge[] = {0xA5, 0x5A, 0x01, 0x10, 0xFF, 0xFF, 0x00, 0x00};
  bytes.insert(bytes.end(), huge, huge + 8);
  const auto good = motion_frame(4, 0.04, 0.0);
  bytes.insert(bytes.end(), good.begin(), good.end());
  FrameDecoder d;
  Collected c;
  feed(d, bytes, c);
  ASSERT_EQ(c.motion.size(), 1u);
  EXPECT_EQ(c.seq[0], 4);
  EXPECT_EQ(d.stats().bad_version, 1u);
  EXPECT_EQ(d.stats().unknown_type, 1u);
  EXPECT_EQ(d.stats().bad_length, 2u);
}

TEST(Decoder, RejectsNonFiniteMotion) {
  FrameDecoder d;
  Collected c;
  feed(d, motion_frame(1, std::numeric_limits<double>::quiet_NaN(), 0.0), c);
  EXPECT_TRUE(c.motion.empty());
  EXPECT_EQ(d.stats().frames_ok, 1u);  // a well-formed frame: the parser rejects its values
}

TEST(Decoder, SurvivesRandomBytesAndStillDecodesFramesAfterThem) {
  std::mt19937 rng(42);
  std::vector<std::uint8_t> bytes(100000);
  for (auto& b : bytes) b = static_cast<std::uint8_t>(rng());
  const auto good = motion_frame(9, 0.09, 0.5);
  // a tail of good frames must all come out after the noise
  for (int i = 0; i < 3; ++i) bytes.insert(bytes.end(), good.begin(), good.end());
  FrameDecoder d;
  Collected c;
  feed(d, bytes, c, 997);
  ASSERT_GE(c.motion.size(), 3u);
  EXPECT_EQ(c.motion.back().rotation, 0.5);
  EXPECT_GT(d.stats().bytes_skipped, 90000u);
}

TEST(Frame, DocumentedExamplesMatchByteForByte) {
  // docs/protocol.md §5
  auto hex = [](const std::uint8_t* p, std::size_t n) {
    std::string s;
    char b[4];
    for (std::size_t i = 0; i < n; ++i) {
      std::snprintf(b, sizeof b, i ? " %02x" : "%02x", p[i]);
      s += b;
    }
    return s;
  };
  std::uint8_t f[kMaxFrame];
  Motion m{7000, 0.0125, 0.5, 0};
  std::size_t n = encode_motion(m, 7, f);
  EXPECT_EQ(hex(f, n),
            "a5 5a 01 10 16 00 07 00 58 1b 00 00 9a 99 99 99 99 99 89 3f 00 00 00 00 00 00 e0 3f "
            "00 00 17 c7");
  n = encode_force(Force{7, 0.25, -0.001, 0}, 3, f);
  EXPECT_EQ(hex(f, n),
            "a5 5a 01 20 13 00 03 00 07 00 00 00 00 00 00 00 d0 3f fc a9 f1 d2 4d 62 50 bf 00 35 "
            "f9");
  n = encode_heartbeat(0x0102, f);
  EXPECT_EQ(hex(f, n), "a5 5a 01 30 00 00 02 01 1d 31");
}
