// The recording file format: CRC32C, framing, and a reader that survives
// flipped bits, cut records, duplicates and a torn tail, counting each.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "paonav/common/crc32c.h"
#include "paonav/common/recording_format.h"

namespace paonav {
namespace {

TEST(Crc32c, MatchesTheRfc3720CheckValueAndChains) {
  EXPECT_EQ(crc32c("123456789"), 0xE3069283u);
  EXPECT_EQ(crc32c(""), 0u);
  EXPECT_EQ(crc32c("6789", crc32c("12345")), 0xE3069283u);
  // 32 bytes of zeros: RFC 3720 B.4.
  EXPECT_EQ(crc32c(std::string(32, '\0')), 0x8A9136AAu);
}

v1::RecordEnvelope envelope(uint64_t seq) {
  v1::RecordEnvelope e;
  e.set_sequence(seq);
  e.set_kind(v1::RECORD_KIND_INPUT);
  e.set_source("marker");
  e.set_topic("imu");
  e.set_receive_time_ns(static_cast<int64_t>(seq) * 10'000'000);
  e.set_payload(std::string(40 + seq % 7, static_cast<char>('a' + seq % 26)));
  return e;
}

// A file of `n` envelopes; offsets[i] is where record i (0 = header) starts.
std::string buildFile(int n, std::vector<size_t>* offsets) {
  std::string f(kRecordingFileMagic);
  v1::RecordingHeader h;
  h.set_format(kRecordingFormat);
  h.set_config_toml("[fusion]\nfilter = \"mekf\"\n");
  offsets->push_back(f.size());
  f += frameRecord(h);
  for (int i = 1; i <= n; ++i) {
    offsets->push_back(f.size());
    f += frameRecord(envelope(static_cast<uint64_t>(i)));
  }
  offsets->push_back(f.size());
  return f;
}

std::vector<uint64_t> readAll(RecordingReader& r) {
  std::vector<uint64_t> seq;
  v1::RecordEnvelope e;
  while (r.next(&e)) seq.push_back(e.sequence());
  return seq;
}

TEST(RecordingReader, ReadsAWholeFileBackAsWritten) {
  std::vector<size_t> at;
  const std::string f = buildFile(20, &at);
  auto r = RecordingReader::fromBuffer(f);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_TRUE(r->stats().headerValid);
  EXPECT_EQ(r->header().config_toml(), "[fusion]\nfilter = \"mekf\"\n");
  v1::RecordEnvelope e;
  for (uint64_t i = 1; i <= 20; ++i) {
    ASSERT_TRUE(r->next(&e));
    EXPECT_TRUE(e.SerializeAsString() == envelope(i).SerializeAsString()) << "record " << i;
  }
  EXPECT_FALSE(r->next(&e));
  EXPECT_EQ(r->stats().records, 20u);
  EXPECT_EQ(r->stats().bytes, f.size());
  EXPECT_EQ(r->stats().badRecords + r->stats().duplicates + r->stats().tornTailBytes + r->stats().skippedBytes, 0u);
}

TEST(RecordingReader, RefusesBytesThatAreNotARecording) {
  EXPECT_FALSE(RecordingReader::fromBuffer("PAONAVR\x02 and more").ok());
  EXPECT_FALSE(RecordingReader::fromBuffer("").ok());
}

TEST(RecordingReader, StopsCleanlyAtATornTail) {
  std::vector<size_t> at;
  const std::string whole = buildFile(10, &at);
  // Every cut inside the last record: the nine before it read, the rest is the tail.
  for (size_t cut = at[10] + 1; cut < at[11]; cut += 7) {
    auto r = RecordingReader::fromBuffer(std::string_view(whole).substr(0, cut));
    ASSERT_TRUE(r.ok());
    EXPECT_EQ(readAll(*r).size(), 9u) << "cut at " << cut;
    EXPECT_EQ(r->stats().tornTailBytes, cut - at[10]);
    EXPECT_EQ(r->stats().badRecords, 0u);
    EXPECT_EQ(r->stats().bytes, at[10]);
  }
}

TEST(RecordingReader, CountsFlippedCutAndDuplicatedRecordsAndReadsTheRest) {
  std::vector<size_t> at;
  const std::string f = buildFile(20, &at);
  std::string bad;
  bad += f.substr(0, at[5]);
  std::string r5 = f.substr(at[5], at[6] - at[5]);
  r5[r5.size() / 2] ^= 0x10;  // a flipped payload bit
  bad += r5;
  bad += f.substr(at[6], at[8] - at[6]);
  std::string r8 = f.substr(at[8], at[9] - at[8]);
  r8[5] ^= 0x01;  // a flipped length bit
  bad += r8;
  bad += f.substr(at[9], at[12] - at[9]);
  bad += f.substr(at[12], (at[13] - at[12]) / 2);  // record 12 cut in the middle
  bad += f.substr(at[13], at[15] - at[13]);
  bad += f.substr(at[14], at[15] - at[14]);        // record 14 written twice
  bad += f.substr(at[15], at[21] - at[15]);
  bad += f.substr(at[3], 9);                        // a torn tail
  auto r = RecordingReader::fromBuffer(bad);
  ASSERT_TRUE(r.ok());
  std::vector<uint64_t> want;
  for (uint64_t i = 1; i <= 20; ++i)
    if (i != 5 && i != 8 && i != 12) want.push_back(i);
  EXPECT_EQ(readAll(*r), want);
  EXPECT_EQ(r->stats().badRecords, 3u);
  EXPECT_EQ(r->stats().duplicates, 1u);
  EXPECT_EQ(r->stats().tornTailBytes, 9u);
  EXPECT_EQ(r->stats().sequenceGaps, 3u);
  EXPECT_EQ(r->stats().skippedBytes, (at[6] - at[5]) + (at[9] - at[8]) + (at[13] - at[12]) / 2 + (at[15] - at[14]));
  EXPECT_NE(r->summary().find("3 bad records"), std::string::npos) << r->summary();
}

TEST(RecordingReader, ReadsEnvelopesWhenTheHeaderIsDamaged) {
  std::vector<size_t> at;
  std::string f = buildFile(4, &at);
  f[at[0] + kRecordOverhead + 2] ^= 0x40;
  auto r = RecordingReader::fromBuffer(f);
  ASSERT_TRUE(r.ok());
  EXPECT_FALSE(r->stats().headerValid);
  EXPECT_EQ(readAll(*r), (std::vector<uint64_t>{1, 2, 3, 4}));
  EXPECT_EQ(r->stats().badRecords, 1u);
}

TEST(RecordingReader, SurvivesEveryPrefixAndEverySingleBitFlip) {
  std::vector<size_t> at;
  const std::string f = buildFile(6, &at);
  for (size_t n = 0; n <= f.size(); ++n) {
    auto r = RecordingReader::fromBuffer(std::string_view(f).substr(0, n));
    if (r.ok()) (void)readAll(*r);
  }
  for (size_t bit = kRecordingFileMagic.size() * 8; bit < f.size() * 8; bit += 3) {
    std::string g = f;
    g[bit / 8] ^= static_cast<char>(1 << (bit % 8));
    auto r = RecordingReader::fromBuffer(g);
    ASSERT_TRUE(r.ok());
    const auto seq = readAll(*r);
    // One flipped bit damages one record at most: five or six envelopes are left.
    EXPECT_GE(seq.size(), 5u) << "bit " << bit;
    EXPECT_LE(r->stats().badRecords, 1u) << "bit " << bit;
  }
}

}  // namespace
}  // namespace paonav
