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

// the bytes as docs/protocol.md §5 writes them: two hex digits each, separated by spaces
std::string hex(const std::uint8_t* p, std::size_t n) {
  std::string s;
  char b[4];
  for (std::size_t i = 0; i < n; ++i) {
    std::snprintf(b, sizeof b, i ? " %02x" : "%02x", p[i]);
    s += b;
  }
  return s;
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
  // a version nobody speaks (3), valid CRC
  auto v = motion_frame(1, 0.01, 0.0);
  v[2] = 3;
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

// ---------------------------------------------------------------------------------------------
// version 2: N channels (docs/protocol.md §2.2)

namespace {

HelloV2 hello_v2(int n) {
  HelloV2 h;
  std::strcpy(h.name.data(), "coax");
  h.n_channels = static_cast<std::uint8_t>(n);
  for (int c = 0; c < n; ++c) {
    ChannelCaps& k = h.channel[static_cast<std::size_t>(c)];
    k.max_force = 1.0 + c;
    k.max_torque = 0.01 * (c + 1);
    k.insertion_resolution = 1e-6;
    k.rotation_resolution = 1e-4;
    k.insertion_min = -0.01;
    k.insertion_max = 1.5 + c;
    k.rotation_min = -100.0;
    k.rotation_max = 100.0;
  }
  return h;
}

// decodes `bytes` and returns the frames' (version, type, payload)
struct Got {
  std::uint8_t version;
  MsgType type;
  std::vector<std::uint8_t> payload;
};
std::vector<Got> decode(const std::vector<std::uint8_t>& bytes, FrameDecoder& d) {
  std::vector<Got> out;
  d.push(bytes.data(), bytes.size(), [&](const Frame& f) {
    out.push_back({f.version, f.type, {f.payload.begin(), f.payload.end()}});
  });
  return out;
}

std::vector<std::uint8_t> frame_bytes(const std::uint8_t* f, std::size_t n) { return {f, f + n}; }

// re-seals a frame whose bytes were changed (a valid CRC over the change)
void reseal(std::vector<std::uint8_t>& v) {
  const std::uint16_t c = crc16(v.data() + 2, v.size() - 4);
  v[v.size() - 2] = static_cast<std::uint8_t>(c);
  v[v.size() - 1] = static_cast<std::uint8_t>(c >> 8);
}

}  // namespace

TEST(FrameV2, EveryMessageRoundTripsBitExactForOneTwoAndThreeChannels) {
  for (int n = 1; n <= kMaxChannels; ++n) {
    std::uint8_t f[kMaxFrame];
    std::vector<std::uint8_t> bytes;
    auto add = [&](std::size_t k) {
      ASSERT_GT(k, 0u);
      bytes.insert(bytes.end(), f, f + k);
    };
    const HelloV2 h = hello_v2(n);
    add(encode_hello_v2(h, 1, f));
    add(encode_hello_ack_v2(HelloAckV2{2000, 40, static_cast<std::uint8_t>(n)}, 2, f));
    MotionV2 m;
    m.device_time_us = 123456;
    m.buttons = 5;
    m.n_channels = static_cast<std::uint8_t>(n);
    ForceV2 fc;
    fc.answered_sequence = 3;
    fc.n_channels = static_cast<std::uint8_t>(n);
    for (int c = 0; c < n; ++c) {
      m.channel[static_cast<std::size_t>(c)] = {0.1 / 3.0 * (c + 1), -1e-300 * (c + 1)};
      fc.channel[static_cast<std::size_t>(c)] = {0.7 / 3.0 * (c + 1), -2e-5 * c,
                                                 static_cast<std::uint8_t>(c + 1)};
    }
    add(encode_motion_v2(m, 3, f));
    add(encode_force_v2(fc, 4, f));
    add(encode_heartbeat(5, f, kVersion2));
    add(encode_fault(Fault{3, 9}, 6, f, kVersion2));
    FrameDecoder d;
    const auto got = decode(bytes, d);
    ASSERT_EQ(got.size(), 6u) << n << " channels";
    for (const auto& g : got) EXPECT_EQ(g.version, kVersion2);
    EXPECT_EQ(got[0].payload.size(), 33u + 64u * static_cast<unsigned>(n));
    HelloV2 h2;
    HelloAckV2 a2;
    MotionV2 m2;
    ForceV2 f2;
    Fault fl;
    ASSERT_TRUE(parse_hello_v2(got[0].payload, h2));
    ASSERT_TRUE(parse_hello_ack_v2(got[1].payload, a2));
    ASSERT_TRUE(parse_motion_v2(got[2].payload, m2));
    ASSERT_TRUE(parse_force_v2(got[3].payload, f2));
    EXPECT_EQ(got[4].type, MsgType::kHeartbeat);
    ASSERT_TRUE(parse_fault(got[5].payload, fl));
    EXPECT_STREQ(h2.name.data(), "coax");
    EXPECT_EQ(h2.n_channels, n);
    EXPECT_EQ(a2.n_channels, n);
    EXPECT_EQ(a2.rate_hz, 2000u);
    EXPECT_EQ(m2.n_channels, n);
    EXPECT_EQ(m2.device_time_us, 123456u);
    EXPECT_EQ(m2.buttons, 5);
    EXPECT_EQ(f2.answered_sequence, 3);
    EXPECT_EQ(fl.detail, 9);
    for (int c = 0; c < n; ++c) {
      const auto i = static_cast<std::size_t>(c);
      EXPECT_EQ(std::memcmp(&h2.channel[i], &h.channel[i], sizeof(ChannelCaps)), 0);
      EXPECT_EQ(m2.channel[i].insertion, m.channel[i].insertion);  // binary64: bit exact
      EXPECT_EQ(m2.channel[i].rotation, m.channel[i].rotation);
      EXPECT_EQ(f2.channel[i].force, fc.channel[i].force);
      EXPECT_EQ(f2.channel[i].torque, fc.channel[i].torque);
      EXPECT_EQ(f2.channel[i].flags, fc.channel[i].flags);
    }
    EXPECT_EQ(d.stats().frames_dropped(), 0u);
  }
}

TEST(FrameV2, AVersionOneStreamDecodesExactlyAsBefore) {
  // version 1 frames keep their bytes, sizes and the 128-byte length bound
  std::uint8_t f[kMaxFrame];
  Hello h;
  h.max_force = 1;
  EXPECT_EQ(encode_hello(h, 0, f), 10u + 97u);
  EXPECT_EQ(f[2], kVersion);
  EXPECT_EQ(encode_motion(Motion{}, 0, f), 32u);
  EXPECT_EQ(encode_force(Force{}, 0, f), 29u);
  // a version 1 header declaring 129..256 bytes is impossible, as before: resync one byte on
  const std::uint8_t v1_long[] = {0xA5, 0x5A, 0x01, 0x10, 0xC8, 0x00, 0x00, 0x00};
  std::vector<std::uint8_t> bytes(v1_long, v1_long + 8);
  const auto good = motion_frame(4, 0.04, 0.0);
  bytes.insert(bytes.end(), good.begin(), good.end());
  FrameDecoder d;
  Collected c;
  feed(d, bytes, c);
  ASSERT_EQ(c.motion.size(), 1u);
  EXPECT_EQ(d.stats().bad_length, 1u);
  // and a version 1 encoder refuses a payload a version 1 decoder would refuse
  std::uint8_t big[129] = {};
  EXPECT_EQ(encode_frame(MsgType::kMotion, 0, big, f), 0u);
  EXPECT_GT(encode_frame(MsgType::kMotion, 0, big, f, kVersion2), 0u);
}

TEST(FrameV2, HostileHellosAreRejectedWithAOneLineReasonNamingTheField) {
  struct Case {
    const char* what;
    void (*spoil)(HelloV2&);
    const char* reason;
  };
  const Case cases[] = {
      {"nan force", [](HelloV2& h) { h.channel[1].max_force = std::nan(""); },
       "hello v2: channel 1: max_force is not a finite number in (0, 100] N"},
      {"zero force", [](HelloV2& h) { h.channel[0].max_force = 0.0; },
       "hello v2: channel 0: max_force is not a finite number in (0, 100] N"},
      {"negative force", [](HelloV2& h) { h.channel[2].max_force = -1.0; },
       "hello v2: channel 2: max_force is not a finite number in (0, 100] N"},
      {"huge force", [](HelloV2& h) { h.channel[2].max_force = 100.5; },
       "hello v2: channel 2: max_force is not a finite number in (0, 100] N"},
      {"inf torque", [](HelloV2& h) { h.channel[1].max_torque = INFINITY; },
       "hello v2: channel 1: max_torque is not a finite number in (0, 10] N m"},
      {"huge torque", [](HelloV2& h) { h.channel[0].max_torque = 11.0; },
       "hello v2: channel 0: max_torque is not a finite number in (0, 10] N m"},
      {"negative resolution", [](HelloV2& h) { h.channel[1].rotation_resolution = -1e-3; },
       "hello v2: channel 1: a resolution is not a finite number in [0, 1]"},
      {"min > max", [](HelloV2& h) { h.channel[2].insertion_min = 5.0; },
       "hello v2: channel 2: insertion range is not min <= max within [-10, 10] m"},
      {"range too wide", [](HelloV2& h) { h.channel[0].rotation_max = 1e8; },
       "hello v2: channel 0: rotation range is not min <= max within [-1e7, 1e7] rad"},
  };
  for (const Case& k : cases) {
    HelloV2 h = hello_v2(3);
    k.spoil(h);
    std::uint8_t f[kMaxFrame];
    const std::size_t n = encode_hello_v2(h, 0, f);
    ASSERT_GT(n, 0u);
    HelloV2 out = hello_v2(1);
    const char* why = nullptr;
    EXPECT_FALSE(parse_hello_v2({f + kHeaderSize, n - kHeaderSize - kCrcSize}, out, &why))
        << k.what;
    ASSERT_NE(why, nullptr) << k.what;
    EXPECT_STREQ(why, k.reason);
    EXPECT_EQ(std::strchr(why, '\n'), nullptr);
    EXPECT_EQ(out.n_channels, 1) << "a rejected hello leaves the output alone";
  }
}

TEST(FrameV2, WrongChannelCountsTruncationOversizeAndBadCrcAreDroppedAndCounted) {
  std::uint8_t f[kMaxFrame];
  std::vector<std::uint8_t> bytes;
  FrameDecoder d;
  // 1. channel count 4 in a payload of 3 channels' size: well-formed frame, parser says no
  auto h = frame_bytes(f, encode_hello_v2(hello_v2(3), 0, f));
  h[kHeaderSize + kDeviceNameSize] = 4;
  reseal(h);
  // 2. channel count 0 in a motion of 1 channel's size
  MotionV2 m;
  m.n_channels = 2;
  auto mz = frame_bytes(f, encode_motion_v2(m, 1, f));
  mz[kHeaderSize + 6] = 0;
  reseal(mz);
  // 3. channel count 3 in a motion of 2 channels' size
  auto m3 = frame_bytes(f, encode_motion_v2(m, 2, f));
  m3[kHeaderSize + 6] = 3;
  reseal(m3);
  for (const auto* v : {&h, &mz, &m3}) bytes.insert(bytes.end(), v->begin(), v->end());
  const auto got = decode(bytes, d);
  ASSERT_EQ(got.size(), 3u);
  HelloV2 hh;
  MotionV2 mm;
  const char* why = nullptr;
  EXPECT_FALSE(parse_hello_v2(got[0].payload, hh, &why));
  EXPECT_STREQ(why, "hello v2: channel count is not 1, 2 or 3");
  EXPECT_FALSE(parse_motion_v2(got[1].payload, mm, &why));
  EXPECT_STREQ(why, "motion v2: channel count is not 1, 2 or 3");
  EXPECT_FALSE(parse_motion_v2(got[2].payload, mm, &why));
  EXPECT_STREQ(why, "motion v2: payload size does not match its channel count");

  // 4. sizes no channel count has (a 4-channel motion, 71 bytes), an oversized length (257),
  // a truncated 3-channel hello and a bad CRC: dropped, then a good frame still comes through
  FrameDecoder d2;
  bytes.clear();
  std::uint8_t p71[71] = {};
  p71[6] = 4;
  auto big = frame_bytes(f, encode_frame(MsgType::kMotion, 3, p71, f, kVersion2));
  bytes.insert(bytes.end(), big.begin(), big.end());
  const std::uint8_t oversized[] = {0xA5, 0x5A, 0x02, 0x01, 0x01, 0x01, 0x00, 0x00};
  bytes.insert(bytes.end(), oversized, oversized + 8);
  auto cut = frame_bytes(f, encode_hello_v2(hello_v2(3), 4, f));
  cut.resize(cut.size() - 40);
  bytes.insert(bytes.end(), cut.begin(), cut.end());
  auto crc = frame_bytes(f, encode_motion_v2(m, 5, f));
  crc[kHeaderSize + 9] ^= 0x01;
  bytes.insert(bytes.end(), crc.begin(), crc.end());
  auto ok = frame_bytes(f, encode_motion_v2(m, 6, f));
  bytes.insert(bytes.end(), ok.begin(), ok.end());
  const auto got2 = decode(bytes, d2);
  ASSERT_EQ(got2.size(), 1u);
  EXPECT_EQ(got2[0].payload.size(), motion_v2_size(2));
  EXPECT_EQ(d2.stats().bad_length, 2u);  // the 71-byte motion and the 257-byte header
  EXPECT_GE(d2.stats().bad_crc, 2u);     // the truncated hello (its "CRC" is other bytes), the flip
  // encoders refuse channel counts outside 1..3
  HelloV2 h0 = hello_v2(1);
  h0.n_channels = 0;
  EXPECT_EQ(encode_hello_v2(h0, 0, f), 0u);
  m.n_channels = 4;
  EXPECT_EQ(encode_motion_v2(m, 0, f), 0u);
}

TEST(FrameV2, RejectsNonFiniteChannelValues) {
  std::uint8_t f[kMaxFrame];
  MotionV2 m;
  m.n_channels = 3;
  m.channel[2].rotation = std::numeric_limits<double>::infinity();
  const std::size_t n = encode_motion_v2(m, 0, f);
  MotionV2 out;
  const char* why = nullptr;
  EXPECT_FALSE(parse_motion_v2({f + kHeaderSize, n - kHeaderSize - kCrcSize}, out, &why));
  EXPECT_STREQ(why, "motion v2: a channel's insertion or rotation is not finite");
  ForceV2 fc;
  fc.n_channels = 2;
  fc.channel[1].force = std::nan("");
  const std::size_t k = encode_force_v2(fc, 0, f);
  ForceV2 fo;
  EXPECT_FALSE(parse_force_v2({f + kHeaderSize, k - kHeaderSize - kCrcSize}, fo, &why));
}

TEST(FrameV2, DocumentedExamplesMatchByteForByte) {
  // docs/protocol.md §5, version 2
  std::uint8_t f[kMaxFrame];
  MotionV2 m;
  m.device_time_us = 7000;
  m.n_channels = 2;
  m.channel[0] = {0.0125, 0.5};
  m.channel[1] = {0.25, -1.0};
  std::size_t n = encode_motion_v2(m, 7, f);
  EXPECT_EQ(hex(f, n),
            "a5 5a 02 10 27 00 07 00 58 1b 00 00 00 00 02 9a 99 99 99 99 99 89 3f 00 00 00 00 00 "
            "00 e0 3f 00 00 00 00 00 00 d0 3f 00 00 00 00 00 00 f0 bf 02 1e");
  ForceV2 fc;
  fc.answered_sequence = 7;
  fc.n_channels = 2;
  fc.channel[0] = {0.25, -0.001, 0};
  fc.channel[1] = {0.5, 0.0, kForceClamped};
  n = encode_force_v2(fc, 3, f);
  EXPECT_EQ(hex(f, n),
            "a5 5a 02 20 25 00 03 00 07 00 02 00 00 00 00 00 00 d0 3f fc a9 f1 d2 4d 62 50 bf 00 "
            "00 00 00 00 00 00 e0 3f 00 00 00 00 00 00 00 00 02 c7 af");
  n = encode_hello_ack_v2(HelloAckV2{1000, 50, 2}, 1, f);
  EXPECT_EQ(hex(f, n), "a5 5a 02 02 07 00 01 00 e8 03 00 00 32 00 02 97 a8");
  n = encode_heartbeat(0x0102, f, kVersion2);
  EXPECT_EQ(hex(f, n), "a5 5a 02 30 00 00 02 01 fd ff");
  HelloV2 h;
  std::strcpy(h.name.data(), "coax-2ch");
  h.n_channels = 2;
  h.channel[0] = {4.0, 0.05, 1e-6, 1e-4, 0.0, 1.5, -1000.0, 1000.0};
  h.channel[1] = {2.0, 0.02, 1e-6, 1e-4, 0.0, 1.8, -1000.0, 1000.0};
  n = encode_hello_v2(h, 0, f);
  ASSERT_EQ(n, 171u);
  EXPECT_EQ(hex(f, n),
            "a5 5a 02 01 a1 00 00 00 63 6f 61 78 2d 32 63 68 00 00 00 00 00 00 00 00 00 00 00 00 "
            "00 00 00 00 00 00 00 00 00 00 00 00 02 00 00 00 00 00 00 10 40 9a 99 99 99 99 99 a9 "
            "3f 8d ed b5 a0 f7 c6 b0 3e 2d 43 1c eb e2 36 1a 3f 00 00 00 00 00 00 00 00 00 00 00 "
            "00 00 00 f8 3f 00 00 00 00 00 40 8f c0 00 00 00 00 00 40 8f 40 00 00 00 00 00 00 00 "
            "40 7b 14 ae 47 e1 7a 94 3f 8d ed b5 a0 f7 c6 b0 3e 2d 43 1c eb e2 36 1a 3f 00 00 00 "
            "00 00 00 00 00 cd cc cc cc cc cc fc 3f 00 00 00 00 00 40 8f c0 00 00 00 00 00 40 8f "
            "40 70 f0");
}
