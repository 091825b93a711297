// CURVE key files, allow-lists and the ZAP handler (DESIGN §7): what a key
// file on disk may look like, and who gets through a server socket.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <thread>
#include <vector>

#include "paonav/common/atomic_file.h"
#include "paonav/common/curve_keys.h"
#include "paonav/common/link_security.h"
#include "paonav/common/transport.h"
#include "paonav/common/zap_handler.h"

namespace paonav {
namespace {

namespace fs = std::filesystem;

fs::path freshDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("paonav-keys-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

mode_t modeOf(const fs::path& p) {
  struct stat st {};
  EXPECT_EQ(::stat(p.c_str(), &st), 0);
  return st.st_mode & 0777;
}

TEST(CurveKeyFiles, KeygenOutputRoundTripsWithSafeModes) {
  const auto dir = freshDir("roundtrip");
  auto w = writeKeyPair(dir, "paonavd");
  ASSERT_TRUE(w.ok()) << w.error().describe();
  EXPECT_EQ(modeOf(w->secretFile), 0600u);
  EXPECT_EQ(modeOf(w->publicFile), 0644u);
  auto back = readSecretKeyFile(w->secretFile);
  ASSERT_TRUE(back.ok()) << back.error().describe();
  EXPECT_EQ(back->id, "paonavd");
  EXPECT_EQ(back->keys.publicKey, w->pair.keys.publicKey);
  EXPECT_EQ(back->keys.secretKey, w->pair.keys.secretKey);
  auto pub = readPublicKeyFile(w->publicFile);
  ASSERT_TRUE(pub.ok()) << pub.error().describe();
  EXPECT_EQ(pub->publicKey, w->pair.keys.publicKey);
  // The public file holds no secret.
  EXPECT_EQ(readFile(w->publicFile).valueOr("").find(w->pair.keys.secretKey), std::string::npos);
  // A second keygen must not silently replace a key others have pinned.
  auto again = writeKeyPair(dir, "paonavd");
  ASSERT_FALSE(again.ok());
  EXPECT_NE(again.error().message.find("exists"), std::string::npos) << again.error().message;
  EXPECT_EQ(readSecretKeyFile(w->secretFile)->keys.secretKey, w->pair.keys.secretKey);
  fs::remove_all(dir);
}

TEST(CurveKeyFiles, ASecretKeyReadableByOthersIsRefusedWithTheFix) {
  const auto dir = freshDir("perm");
  auto w = writeKeyPair(dir, "marker");
  ASSERT_TRUE(w.ok());
  for (mode_t bad : {0640u, 0604u, 0660u}) {
    ASSERT_EQ(::chmod(w->secretFile.c_str(), bad), 0);
    auto k = readSecretKeyFile(w->secretFile);
    ASSERT_FALSE(k.ok()) << std::oct << bad;
    EXPECT_NE(k.error().message.find(w->secretFile.string()), std::string::npos) << k.error().message;
    EXPECT_NE(k.error().message.find("chmod 600"), std::string::npos) << k.error().message;
  }
  ASSERT_EQ(::chmod(w->secretFile.c_str(), 0400), 0);
  EXPECT_TRUE(readSecretKeyFile(w->secretFile).ok());
  fs::remove_all(dir);
}

TEST(CurveKeyFiles, AnEditedOrMismatchedKeyFileIsRefused) {
  const auto dir = freshDir("edited");
  auto a = writeKeyPair(dir, "a");
  auto b = writeKeyPair(dir, "b");
  ASSERT_TRUE(a.ok() && b.ok());
  // a's secret with b's public: peers would pin a key nobody holds.
  const fs::path mixed = dir / "mixed.key";
  ASSERT_TRUE(writeFileAtomic(mixed, "id = \"mixed\"\npublic = \"" + b->pair.keys.publicKey + "\"\nsecret = \"" +
                                         a->pair.keys.secretKey + "\"\n").ok());
  ::chmod(mixed.c_str(), 0600);
  auto m = readSecretKeyFile(mixed);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.error().message.find("does not match"), std::string::npos) << m.error().message;
  const fs::path shortKey = dir / "short.pub";
  ASSERT_TRUE(writeFileAtomic(shortKey, "id = \"s\"\npublic = \"abc\"\n").ok());
  auto s = readPublicKeyFile(shortKey);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("public"), std::string::npos) << s.error().message;
  fs::remove_all(dir);
}

TEST(AllowList, EntriesRoundTripAndDuplicatesOrBadRolesAreRefused) {
  const auto dir = freshDir("allow");
  auto a = writeKeyPair(dir, "nurse");
  auto b = writeKeyPair(dir, "surgeon");
  ASSERT_TRUE(a.ok() && b.ok());
  const fs::path list = dir / "clients.toml";
  ASSERT_TRUE(appendAllowList(list, {"nurse", KeyRole::kWatch, a->pair.keys.publicKey}).ok());
  ASSERT_TRUE(appendAllowList(list, {"surgeon", KeyRole::kCommand, b->pair.keys.publicKey}).ok());
  EXPECT_FALSE(appendAllowList(list, {"nurse", KeyRole::kCommand, b->pair.keys.publicKey}).ok());
  EXPECT_FALSE(appendAllowList(list, {"other", KeyRole::kCommand, a->pair.keys.publicKey}).ok());
  auto read = readAllowList(list);
  ASSERT_TRUE(read.ok()) << read.error().describe();
  ASSERT_EQ(read->size(), 2u);
  EXPECT_EQ((*read)[0].id, "nurse");
  EXPECT_EQ((*read)[0].role, KeyRole::kWatch);
  EXPECT_EQ((*read)[1].role, KeyRole::kCommand);
  const fs::path bad = dir / "bad.toml";
  ASSERT_TRUE(writeFileAtomic(bad, "[[client]]\nid = \"x\"\nrole = \"admin\"\npublic = \"" + a->pair.keys.publicKey + "\"\n").ok());
  auto r = readAllowList(bad);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("role"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("bad.toml"), std::string::npos) << r.error().message;
  fs::remove_all(dir);
}

// Adversarial review (issue 11): the files that decide who may command and
// which device is genuine are trusted whatever their mode. Anyone who can
// write the allow-list adds a command key; anyone who can write a pinned
// .pub file makes paonavd trust a rogue device.
TEST(AdversaryKeyFiles, AnAllowListWritableByOthersIsRefused) {
  const auto dir = freshDir("adv-allow");
  auto a = writeKeyPair(dir, "surgeon");
  ASSERT_TRUE(a.ok());
  const fs::path list = dir / "clients.toml";
  ASSERT_TRUE(appendAllowList(list, {"surgeon", KeyRole::kCommand, a->pair.keys.publicKey}).ok());
  ASSERT_EQ(::chmod(list.c_str(), 0666), 0);
  auto read = readAllowList(list);
  EXPECT_FALSE(read.ok()) << "a world-writable allow-list (mode 0666) was accepted";
  fs::remove_all(dir);
}

TEST(AdversaryKeyFiles, APinnedPublicKeyWritableByOthersIsRefused) {
  const auto dir = freshDir("adv-pub");
  auto a = writeKeyPair(dir, "marker");
  ASSERT_TRUE(a.ok());
  ASSERT_EQ(::chmod(a->publicFile.c_str(), 0666), 0);
  auto pub = readPublicKeyFile(a->publicFile);
  EXPECT_FALSE(pub.ok()) << "a world-writable pinned device key (mode 0666) was accepted";
  fs::remove_all(dir);
}

TEST(CurveKeyFiles, AKeyFileInADirectoryOthersCanWriteIsRefused) {
  const auto dir = freshDir("open-dir");
  auto a = writeKeyPair(dir, "tracker");
  ASSERT_TRUE(a.ok());
  ASSERT_EQ(::chmod(dir.c_str(), 0777), 0);  // anyone could replace tracker.pub
  auto pub = readPublicKeyFile(a->publicFile);
  ASSERT_FALSE(pub.ok());
  EXPECT_NE(pub.error().message.find("chmod go-w " + dir.string()), std::string::npos) << pub.error().message;
  ASSERT_EQ(::chmod(dir.c_str(), 01777), 0);  // sticky, as /tmp: others cannot replace our file
  EXPECT_TRUE(readPublicKeyFile(a->publicFile).ok());
  ASSERT_EQ(::chmod(dir.c_str(), 0755), 0);
  EXPECT_TRUE(readPublicKeyFile(a->publicFile).ok());
  fs::remove_all(dir);
}

TEST(CurveKeyFiles, ALinkIsJudgedByTheFileItOpens) {
  const auto dir = freshDir("link");
  auto a = writeKeyPair(dir, "marker");
  ASSERT_TRUE(a.ok());
  ASSERT_EQ(::chmod(a->publicFile.c_str(), 0666), 0);
  const fs::path link = dir / "pinned.pub";
  fs::create_symlink(a->publicFile, link);  // a symlink's own mode says nothing
  auto pub = readPublicKeyFile(link);
  ASSERT_FALSE(pub.ok());
  EXPECT_NE(pub.error().message.find("chmod 644"), std::string::npos) << pub.error().message;
  ASSERT_EQ(::chmod(a->publicFile.c_str(), 0644), 0);
  EXPECT_TRUE(readPublicKeyFile(link).ok());
  fs::remove_all(dir);
}

// Anyone who reaches a CURVE port can offer a new key per handshake; the
// handler's per-key repeat counts must not grow with them. ZAP requests go
// straight to the handler's socket here (what libzmq sends for each
// handshake), so the flood is fast.
TEST(ZapHandler, ANewKeyPerRefusedHandshakeKeepsItsTableBounded) {
  auto zap = ZapHandler::instance();
  ASSERT_TRUE(zap.ok()) << zap.error().describe();
  (*zap)->setDomain("flood-test", {}, {KeyRole::kCommand});
  (*zap)->setLogRefusals(false);
  zmq::socket_t req(sharedContext(), zmq::socket_type::req);
  req.set(zmq::sockopt::rcvtimeo, 3000);
  req.connect("inproc://zeromq.zap.01");
  const size_t n = ZapHandler::kMaxTrackedRefusers + 300;
  for (size_t i = 0; i < n; ++i) {
    std::string key(32, '\0');
    for (size_t b = 0; b < sizeof i; ++b) key[b] = static_cast<char>((i >> (8 * b)) & 0xff);
    const std::vector<std::string> parts{"1.0", std::to_string(i), "flood-test", "10.0.0.9", "", "CURVE", key};
    for (size_t p = 0; p < parts.size(); ++p)
      req.send(zmq::buffer(parts[p]), p + 1 < parts.size() ? zmq::send_flags::sndmore : zmq::send_flags::none);
    std::vector<std::string> reply;
    zmq::message_t m;
    do {
      ASSERT_TRUE(req.recv(m)) << "the ZAP handler did not answer request " << i;
      reply.push_back(m.to_string());
    } while (m.more());
    ASSERT_GE(reply.size(), 3u);
    ASSERT_EQ(reply[2], "400") << "an unknown key was not refused";
  }
  EXPECT_LE((*zap)->trackedRefusers(), ZapHandler::kMaxTrackedRefusers);
  (void)(*zap)->takeEvents();
  (*zap)->setLogRefusals(true);
}

TEST(LinkSecurity, CurveWithoutKeysRefusesToStartAndSaysHowToFixIt) {
  SecuritySettings s;  // CURVE is the default
  auto ls = LinkSecurity::load(s, true);
  ASSERT_FALSE(ls.ok());
  EXPECT_NE(ls.error().message.find("security.secret_key"), std::string::npos);
  EXPECT_NE(ls.error().message.find("paonav keygen"), std::string::npos);
  s.mode = LinkSecurityMode::kPlaintext;
  auto plain = LinkSecurity::load(s, true);
  ASSERT_TRUE(plain.ok());
  EXPECT_FALSE(plain->curve());
}

// Run in a fresh process (death-test style "threadsafe" re-executes the
// binary for this test alone): there no ZAP handler was ever started.
TEST(LinkSecurityDeathTest, ACurveServerWithoutAZapHandlerRefusesEveryClient) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  const auto dir = freshDir("nohandler");
  ASSERT_TRUE(writeKeyPair(dir, "server").ok());
  ASSERT_TRUE(writeKeyPair(dir, "stranger").ok());
  auto run = [&]() {
    auto server = readSecretKeyFile(dir / "server.key");
    auto stranger = readSecretKeyFile(dir / "stranger.key");
    if (!server.ok() || !stranger.ok()) std::_Exit(2);
    SocketOptions so;
    so.curve = server->keys;
    so.zapDomain = "test-no-handler";
    auto pub = Publisher::bind("tcp://127.0.0.1:*", so);
    if (!pub.ok()) std::_Exit(3);
    SocketOptions co;
    co.curve = stranger->keys;
    co.curve->serverKey = server->keys.publicKey;
    auto sub = Subscriber::connect({pub->endpoint()}, {"nav"}, co);
    if (!sub.ok()) std::_Exit(4);
    int got = 0;
    for (int i = 0; i < 100; ++i) {
      (void)pub->publish("nav", "angles");
      auto m = sub->receive(10);
      got += m.ok() && *m;
    }
    std::_Exit(got == 0 ? 0 : 1);  // 1: an unknown key read the stream (ZAP failed open)
  };
  EXPECT_EXIT(run(), ::testing::ExitedWithCode(0), "");
  fs::remove_all(dir);
}

// A server with its allow-list, and clients with keys of each kind.
class ZapRoles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = freshDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    for (const char* id : {"server", "watcher", "commander", "stranger"}) ASSERT_TRUE(writeKeyPair(dir_, id).ok());
    allow("watcher", KeyRole::kWatch);
    allow("commander", KeyRole::kCommand);
    SecuritySettings s;
    s.secretKey = dir_ / "server.key";
    s.allowList = dir_ / "clients.toml";
    auto ls = LinkSecurity::load(s, true);
    ASSERT_TRUE(ls.ok()) << ls.error().describe();
    server_ = *ls;
  }
  void TearDown() override { fs::remove_all(dir_); }
  void allow(const std::string& id, KeyRole role) {
    auto k = readPublicKeyFile(dir_ / (id + ".pub"));
    ASSERT_TRUE(k.ok());
    k->role = role;
    ASSERT_TRUE(appendAllowList(dir_ / "clients.toml", *k).ok());
  }
  // Client options for key `id` ("" = plaintext), pinned to the server.
  SocketOptions as(const std::string& id) {
    if (id.empty()) return {};
    SecuritySettings s;
    s.secretKey = dir_ / (id + ".key");
    auto ls = LinkSecurity::load(s, false);
    EXPECT_TRUE(ls.ok());
    return ls->client({}, server_.own().keys.publicKey);
  }
  // One request from `id`; the reply, or the error (kTimeout when refused).
  Result<std::string> ask(Replier& rep, const std::string& id, int timeoutMs, PeerInfo* peer = nullptr) {
    auto req = Requester::connect(rep.endpoint(), as(id));
    EXPECT_TRUE(req.ok());
    std::atomic<bool> done{false};
    std::thread server([&] {
      while (!done) {
        auto r = rep.receive(20);
        if (r.ok() && *r) {
          if (peer) *peer = rep.lastPeer();
          (void)rep.reply("pong:" + **r);
        }
      }
    });
    auto reply = req->request("ping", timeoutMs);
    done = true;
    server.join();
    return reply;
  }
  fs::path dir_;
  LinkSecurity server_;
};

TEST_F(ZapRoles, OnlyCommandKeysGetThroughACommandSocketAndTheSenderIsAuthenticated) {
  auto opts = server_.server({}, "test-command", {KeyRole::kCommand});
  ASSERT_TRUE(opts.ok());
  auto rep = Replier::bind("tcp://127.0.0.1:*", *opts);
  ASSERT_TRUE(rep.ok());
  EXPECT_TRUE(rep->encrypted());
  (void)ZapHandler::instance().value()->takeEvents();
  PeerInfo peer;
  auto ok = ask(*rep, "commander", 3000, &peer);
  ASSERT_TRUE(ok.ok()) << ok.error().describe();
  EXPECT_EQ(*ok, "pong:ping");
  EXPECT_EQ(peer.userId, "commander");
  EXPECT_EQ(peer.address, "127.0.0.1");
  for (const std::string id : {"watcher", "stranger", ""}) {
    auto r = ask(*rep, id, 600);
    ASSERT_FALSE(r.ok()) << (id.empty() ? "plaintext" : id) << " got an answer";
    EXPECT_EQ(r.error().code, ErrorCode::kTimeout);
  }
  // The watch key is known (refused for its role), the stranger is not; a
  // plaintext client never gets as far as ZAP (the CURVE handshake fails).
  const auto events = ZapHandler::instance().value()->takeEvents();
  bool watcherRefused = false, strangerRefused = false;
  for (const auto& e : events) {
    if (e.domain != "test-command") continue;
    watcherRefused |= e.keyId == "watcher" && e.reason.find("role watch") != std::string::npos;
    strangerRefused |= e.keyId.empty() && e.publicKey == readPublicKeyFile(dir_ / "stranger.pub")->publicKey;
  }
  EXPECT_TRUE(watcherRefused);
  EXPECT_TRUE(strangerRefused);
}

TEST_F(ZapRoles, TheNavStreamReachesWatchAndCommandKeysAndNobodyElse) {
  auto opts = server_.server({}, "test-nav", {KeyRole::kWatch, KeyRole::kCommand});
  ASSERT_TRUE(opts.ok());
  auto pub = Publisher::bind("tcp://127.0.0.1:*", *opts);
  ASSERT_TRUE(pub.ok());
  std::vector<Subscriber> subs;
  const std::vector<std::string> ids{"watcher", "commander", "stranger", ""};
  for (const auto& id : ids) subs.push_back(Subscriber::connect({pub->endpoint()}, {"nav"}, as(id)).value());
  // Publish for 2 s (long after the admitted ones subscribed) and count.
  std::vector<int> got(ids.size(), 0);
  for (int i = 0; i < 200; ++i) {
    ASSERT_TRUE(pub->publish("nav", "angles " + std::to_string(i)).ok());
    for (size_t s = 0; s < subs.size(); ++s)
      for (;;) {
        auto m = subs[s].receive(s == 0 ? 10 : 0);
        if (!m.ok() || !*m) break;
        ++got[s];
      }
  }
  EXPECT_GT(got[0], 0) << "watch key";
  EXPECT_GT(got[1], 0) << "command key";
  EXPECT_EQ(got[2], 0) << "unknown key";
  EXPECT_EQ(got[3], 0) << "plaintext";
}

TEST_F(ZapRoles, AClientPinnedToAnotherServerKeyGetsNothing) {
  // The host's view of a device: a rogue that binds the device's port with
  // its own key never completes the handshake.
  auto opts = server_.server({}, "test-data", {KeyRole::kWatch});
  ASSERT_TRUE(opts.ok());
  SecuritySettings rogueSettings;
  rogueSettings.secretKey = dir_ / "stranger.key";
  auto rogue = LinkSecurity::load(rogueSettings, false);
  ASSERT_TRUE(rogue.ok());
  SocketOptions rogueServer = *opts;
  rogueServer.curve = rogue->own().keys;  // same allow-list, other server key
  auto pub = Publisher::bind("tcp://127.0.0.1:*", rogueServer);
  ASSERT_TRUE(pub.ok());
  auto sub = Subscriber::connect({pub->endpoint()}, {"imu"}, as("watcher"));  // pinned to "server"
  ASSERT_TRUE(sub.ok());
  int got = 0;
  for (int i = 0; i < 100; ++i) {
    ASSERT_TRUE(pub->publish("imu", "sample").ok());
    auto m = sub->receive(10);
    got += m.ok() && *m;
  }
  EXPECT_EQ(got, 0);
}

}  // namespace
}  // namespace paonav
