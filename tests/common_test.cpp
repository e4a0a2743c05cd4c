// Unit tests of cumulus_common: hashing, Result/Status, atomic file writes and the blob cache.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "common/blob_cache.hpp"
#include "common/files.hpp"
#include "common/hash.hpp"
#include "common/memory.hpp"
#include "common/result.hpp"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace fs = std::filesystem;
using namespace cumulus;

namespace {

// A fresh directory per test (named after the test and the pid so parallel ctest runs never
// share one), removed afterwards.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = "cumulus-common-test-" + std::to_string(::getpid()) + "-" +
                       (info ? std::string(info->test_suite_name()) + "." + info->name() : "x") + "-" +
                       std::to_string(counter_++);
    std::replace(name.begin(), name.end(), '/', '_');
    path_ = fs::temp_directory_path() / name;
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const fs::path& path() const { return path_; }
  fs::path operator/(const std::string& s) const { return path_ / s; }

 private:
  fs::path path_;
  static inline int counter_ = 0;
};

// File names directly inside `dir`, sorted.
std::vector<std::string> listDir(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

std::vector<uint8_t> bytesOf(const std::string& s) { return std::vector<uint8_t>(s.begin(), s.end()); }

std::vector<uint8_t> readAll(const fs::path& p) {
  auto r = readFileBytes(p);
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().message);
  return r.ok() ? r.value() : std::vector<uint8_t>{};
}

void writeRaw(const fs::path& p, const std::vector<uint8_t>& data) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data.data()), std::streamsize(data.size()));
  ASSERT_TRUE(out.good()) << p;
}

uint64_t fnv(const std::string& s) { return Hasher().bytes(s.data(), s.size()).value(); }

// ------------------------------------------------------------------------------------- Hasher

TEST(Hasher, EmptyInputIsTheFnv1aOffsetBasis) {
  EXPECT_EQ(Hasher().value(), 0xcbf29ce484222325ull);
  EXPECT_EQ(fnv(""), 0xcbf29ce484222325ull);
}

TEST(Hasher, MatchesPublishedFnv1a64Values) {
  // Reference values of FNV-1a 64 (Fowler/Noll/Vo test vectors): cache keys and ETags persist on
  // disk and in clients, so the function must be exactly FNV-1a, not merely "some hash".
  EXPECT_EQ(fnv("a"), 0xaf63dc4c8601ec8cull);
  EXPECT_EQ(fnv("foobar"), 0x85944171f73967e8ull);
}

TEST(Hasher, BytesIsIncremental) {
  // Feeding the input in pieces must equal feeding it at once.
  EXPECT_EQ(Hasher().bytes("foo", 3).bytes("bar", 3).value(), fnv("foobar"));
}

TEST(Hasher, StrLengthPrefixingSeparatesFieldBoundaries) {
  // Raw bytes cannot tell ("ab","c") from ("a","bc") ...
  EXPECT_EQ(Hasher().bytes("ab", 2).bytes("c", 1).value(), Hasher().bytes("a", 1).bytes("bc", 2).value());
  // ... which is exactly why str() prefixes the length.
  EXPECT_NE(Hasher().str("ab").str("c").value(), Hasher().str("a").str("bc").value());
  EXPECT_NE(Hasher().str("").str("x").value(), Hasher().str("x").str("").value());
  // An empty string still changes the state (its length is hashed).
  EXPECT_NE(Hasher().str("").value(), Hasher().value());
}

TEST(Hasher, StrHashesLittleEndianLengthThenBytes) {
  const uint8_t len[8] = {3, 0, 0, 0, 0, 0, 0, 0};
  EXPECT_EQ(Hasher().str("abc").value(), Hasher().bytes(len, 8).bytes("abc", 3).value());
}

TEST(Hasher, U64IsLittleEndianRegardlessOfHost) {
  const uint8_t le[8] = {0x08, 0x07, 0x06, 0x05, 0x04, 0x03, 0x02, 0x01};
  EXPECT_EQ(Hasher().u64(0x0102030405060708ull).value(), Hasher().bytes(le, 8).value());
}

TEST(Hasher, F64HashesTheBitPattern) {
  EXPECT_EQ(Hasher().f64(1.0).value(), Hasher().u64(0x3ff0000000000000ull).value());
  // 0.0 and -0.0 compare equal but are different parameters bit-wise; the hash keeps them apart.
  EXPECT_NE(Hasher().f64(0.0).value(), Hasher().f64(-0.0).value());
}

TEST(Hasher, HexIsSixteenLowercaseDigits) {
  EXPECT_EQ(toHex64(0), "0000000000000000");
  EXPECT_EQ(toHex64(0xcbf29ce484222325ull), "cbf29ce484222325");
  EXPECT_EQ(toHex64(0x00000000000000abull), "00000000000000ab");
  EXPECT_EQ(toHex64(UINT64_MAX), "ffffffffffffffff");
  EXPECT_EQ(Hasher().hex(), "cbf29ce484222325");
  EXPECT_EQ(Hasher().bytes("a", 1).hex(), "af63dc4c8601ec8c");
}

// ------------------------------------------------------------------------------- Result/Status

TEST(Result, HoldsValue) {
  Result<int> r = 42;
  ASSERT_TRUE(r.ok());
  EXPECT_TRUE(bool(r));
  EXPECT_EQ(r.value(), 42);
  EXPECT_EQ(*r, 42);
  Result<std::string> s = std::string("hello");
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->size(), 5u);
  std::string moved = std::move(s).value();
  EXPECT_EQ(moved, "hello");
}

TEST(Result, HoldsError) {
  Result<int> r = makeError(ErrorKind::NotFound, "no such thing");
  EXPECT_FALSE(r.ok());
  EXPECT_FALSE(bool(r));
  EXPECT_EQ(r.error().kind, ErrorKind::NotFound);
  EXPECT_EQ(r.error().message, "no such thing");
}

TEST(Result, StatusDefaultsToOk) {
  Status ok;
  EXPECT_TRUE(ok.ok());
  Status bad = makeError(ErrorKind::Io, "disk on fire");
  EXPECT_FALSE(bad.ok());
  EXPECT_FALSE(bool(bad));
  EXPECT_EQ(bad.error().kind, ErrorKind::Io);
  EXPECT_EQ(bad.error().message, "disk on fire");
}

TEST(Result, WithContextPrefixesAndKeepsKind) {
  const Error e = makeError(ErrorKind::Corrupt, "bad crc").withContext("loading LUT x");
  EXPECT_EQ(e.kind, ErrorKind::Corrupt);
  EXPECT_EQ(e.message, "loading LUT x: bad crc");
}

TEST(Result, EveryErrorKindHasADistinctName) {
  const ErrorKind kinds[] = {ErrorKind::InvalidArgument, ErrorKind::NotFound, ErrorKind::Unsupported,
                             ErrorKind::DeviceLost,      ErrorKind::Io,       ErrorKind::Corrupt,
                             ErrorKind::Internal};
  std::set<std::string> names;
  for (ErrorKind k : kinds) {
    const std::string n = toString(k);
    EXPECT_FALSE(n.empty());
    EXPECT_NE(n, "unknown");
    names.insert(n);
  }
  EXPECT_EQ(names.size(), std::size(kinds));
}

// Helpers for the macro tests: `reached` records whether the code after the macro ran.
Status tryStatus(Status in, bool& reached) {
  CUMULUS_TRY(in);
  reached = true;
  return {};
}

Result<int> tryResult(Result<int> in, bool& reached) {
  CUMULUS_TRY(in);
  reached = true;
  return 7;
}

Result<int> assignTwice(Result<int> a, Result<int> b) {
  // Two CUMULUS_ASSIGNs in one scope must not clash (the temporary is named per line).
  CUMULUS_ASSIGN(int x, a);
  CUMULUS_ASSIGN(int y, b);
  return x * 10 + y;
}

Result<std::unique_ptr<int>> makeOwned(bool ok) {
  if (!ok) return makeError(ErrorKind::Internal, "nope");
  return std::make_unique<int>(5);
}

Status assignMoveOnly(bool ok, int& out) {
  // CUMULUS_ASSIGN must move the value out, so move-only types work.
  CUMULUS_ASSIGN(std::unique_ptr<int> p, makeOwned(ok));
  out = *p;
  return {};
}

TEST(ResultMacros, TryPropagatesStatusError) {
  bool reached = false;
  Status s = tryStatus(makeError(ErrorKind::Unsupported, "no GPU"), reached);
  EXPECT_FALSE(reached);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().kind, ErrorKind::Unsupported);
  EXPECT_EQ(s.error().message, "no GPU");

  reached = false;
  EXPECT_TRUE(tryStatus(Status{}, reached).ok());
  EXPECT_TRUE(reached);
}

TEST(ResultMacros, TryPropagatesResultErrorIntoOtherResultType) {
  bool reached = false;
  Result<int> r = tryResult(makeError(ErrorKind::DeviceLost, "gone"), reached);
  EXPECT_FALSE(reached);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::DeviceLost);

  reached = false;
  Result<int> good = tryResult(3, reached);
  EXPECT_TRUE(reached);
  ASSERT_TRUE(good.ok());
  EXPECT_EQ(*good, 7);
}

TEST(ResultMacros, AssignBindsValueOrReturnsError) {
  auto both = assignTwice(4, 2);
  ASSERT_TRUE(both.ok());
  EXPECT_EQ(*both, 42);

  auto firstBad = assignTwice(makeError(ErrorKind::Io, "first"), 2);
  ASSERT_FALSE(firstBad.ok());
  EXPECT_EQ(firstBad.error().message, "first");

  auto secondBad = assignTwice(4, makeError(ErrorKind::NotFound, "second"));
  ASSERT_FALSE(secondBad.ok());
  EXPECT_EQ(secondBad.error().kind, ErrorKind::NotFound);
  EXPECT_EQ(secondBad.error().message, "second");
}

TEST(ResultMacros, AssignWorksWithMoveOnlyTypes) {
  int out = 0;
  EXPECT_TRUE(assignMoveOnly(true, out).ok());
  EXPECT_EQ(out, 5);
  out = 0;
  Status s = assignMoveOnly(false, out);
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(out, 0);
}

// ---------------------------------------------------------------------------------- files

TEST(Files, Crc32MatchesTheStandardCheckValue) {
  // The CRC-32 (IEEE) check value of "123456789"; cache files on disk depend on it.
  EXPECT_EQ(crc32("123456789", 9), 0xcbf43926u);
  EXPECT_EQ(crc32("", 0), 0u);
}

TEST(Files, WriteFileAtomicWritesContentAndLeavesNoTempFiles) {
  TempDir dir;
  const auto target = dir / "out.bin";
  const auto data = bytesOf("hello, atomic world");
  ASSERT_TRUE(writeFileAtomic(target, data).ok());
  EXPECT_EQ(readAll(target), data);
  // Only the target: the temp file was renamed, not copied and left behind.
  EXPECT_EQ(listDir(dir.path()), std::vector<std::string>{"out.bin"});
}

TEST(Files, WriteFileAtomicReplacesExistingFile) {
  TempDir dir;
  const auto target = dir / "out.txt";
  ASSERT_TRUE(writeFileAtomic(target, bytesOf("a much longer first version")).ok());
  ASSERT_TRUE(writeFileAtomic(target, bytesOf("short")).ok());
  // Replaced entirely (not overwritten in place, which would leave the old tail).
  EXPECT_EQ(readAll(target), bytesOf("short"));
  EXPECT_EQ(listDir(dir.path()), std::vector<std::string>{"out.txt"});
}

TEST(Files, WriteFileAtomicWritesEmptyFile) {
  TempDir dir;
  const auto target = dir / "empty";
  ASSERT_TRUE(writeFileAtomic(target, nullptr, 0).ok());
  ASSERT_TRUE(fs::exists(target));
  EXPECT_EQ(fs::file_size(target), 0u);
  EXPECT_EQ(listDir(dir.path()), std::vector<std::string>{"empty"});
}

TEST(Files, WriteFileAtomicCreatesParentDirectories) {
  TempDir dir;
  const auto target = dir.path() / "a" / "b" / "c" / "deep.bin";
  ASSERT_TRUE(writeFileAtomic(target, bytesOf("deep")).ok());
  EXPECT_EQ(readAll(target), bytesOf("deep"));
  EXPECT_EQ(listDir(target.parent_path()), std::vector<std::string>{"deep.bin"});
}

TEST(Files, WriteFileAtomicFailsCleanlyWhenParentIsARegularFile) {
  TempDir dir;
  const auto blocker = dir / "blocker";
  writeRaw(blocker, bytesOf("i am a file"));
  Status s = writeFileAtomic(blocker / "child.bin", bytesOf("x"));
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().kind, ErrorKind::Io);
  EXPECT_FALSE(s.error().message.empty());
  // Nothing new appeared and the blocking file is untouched.
  EXPECT_EQ(listDir(dir.path()), std::vector<std::string>{"blocker"});
  EXPECT_EQ(readAll(blocker), bytesOf("i am a file"));
}

TEST(Files, WriteFileAtomicFailsCleanlyWhenTargetIsADirectory) {
  // rename() over a non-empty directory fails: the temp file must be removed again.
  TempDir dir;
  const auto target = dir / "target";
  fs::create_directories(target / "inside");
  Status s = writeFileAtomic(target, bytesOf("x"));
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().kind, ErrorKind::Io);
  EXPECT_EQ(listDir(dir.path()), std::vector<std::string>{"target"});
}

TEST(Files, TempPathForIsUniqueAndInTheSameDirectory) {
  const fs::path p = "/some/dir/file.lut";
  const auto a = tempPathFor(p), b = tempPathFor(p);
  EXPECT_NE(a, b);
  EXPECT_EQ(a.parent_path(), p.parent_path());  // same directory, so rename() is atomic
  EXPECT_NE(a.filename(), p.filename());
}

TEST(Files, ReadFileOfMissingPathFails) {
  TempDir dir;
  auto b = readFileBytes(dir / "missing");
  ASSERT_FALSE(b.ok());
  EXPECT_EQ(b.error().kind, ErrorKind::Io);
  EXPECT_FALSE(readFileText(dir / "missing").ok());
}

TEST(Files, ReadFileTextReturnsBinaryContentVerbatim) {
  TempDir dir;
  const std::string content("line1\r\nline2\0tail", 17);
  writeRaw(dir / "t", bytesOf(content));
  auto t = readFileText(dir / "t");
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(*t, content);
}

// ------------------------------------------------------------------------------- BlobCache

constexpr uint64_t kKeyA = 0x1234567890abcdefull;
constexpr uint64_t kKeyB = 0x0fedcba987654321ull;

std::vector<uint8_t> payload(size_t n, uint8_t seed) {
  std::vector<uint8_t> v(n);
  for (size_t i = 0; i < n; ++i) v[i] = uint8_t(seed + i * 31);
  return v;
}

TEST(BlobCache, StoreThenLoadRoundTrips) {
  TempDir dir;
  BlobCache cache(dir.path() / "cache");  // not yet existing: store creates it
  const auto data = payload(1000, 7);
  ASSERT_TRUE(cache.store("transmittance", kKeyA, data.data(), data.size()).ok());
  auto loaded = cache.load("transmittance", kKeyA);
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  EXPECT_EQ(*loaded, data);
  EXPECT_EQ(listDir(cache.dir()), std::vector<std::string>{cache.pathFor("transmittance", kKeyA).filename().string()});
}

TEST(BlobCache, EmptyPayloadRoundTrips) {
  TempDir dir;
  BlobCache cache(dir.path());
  ASSERT_TRUE(cache.store("empty", kKeyA, nullptr, 0).ok());
  auto loaded = cache.load("empty", kKeyA);
  ASSERT_TRUE(loaded.ok()) << loaded.error().message;
  EXPECT_TRUE(loaded->empty());
}

TEST(BlobCache, PathNamesTheTableAndTheKey) {
  BlobCache cache("/cache");
  const auto p = cache.pathFor("skyview", kKeyA);
  EXPECT_EQ(p.parent_path(), fs::path("/cache"));
  EXPECT_NE(p.filename().string().find("skyview"), std::string::npos);
  EXPECT_NE(p.filename().string().find(toHex64(kKeyA)), std::string::npos);
  EXPECT_NE(cache.pathFor("skyview", kKeyA), cache.pathFor("skyview", kKeyB));
  EXPECT_NE(cache.pathFor("skyview", kKeyA), cache.pathFor("irradiance", kKeyA));
}

TEST(BlobCache, DifferentNamesAndKeysAreSeparateEntries) {
  TempDir dir;
  BlobCache cache(dir.path());
  const auto a = payload(64, 1), b = payload(64, 2), c = payload(64, 3);
  ASSERT_TRUE(cache.store("t", kKeyA, a.data(), a.size()).ok());
  ASSERT_TRUE(cache.store("t", kKeyB, b.data(), b.size()).ok());
  ASSERT_TRUE(cache.store("u", kKeyA, c.data(), c.size()).ok());
  EXPECT_EQ(cache.load("t", kKeyA).value(), a);
  EXPECT_EQ(cache.load("t", kKeyB).value(), b);
  EXPECT_EQ(cache.load("u", kKeyA).value(), c);
}

TEST(BlobCache, LoadOfMissingEntryIsNotFound) {
  TempDir dir;
  BlobCache cache(dir.path());
  auto r = cache.load("transmittance", kKeyA);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::NotFound);
  // Also when the cache directory itself does not exist.
  BlobCache nowhere(dir.path() / "does" / "not" / "exist");
  auto r2 = nowhere.load("transmittance", kKeyA);
  ASSERT_FALSE(r2.ok());
  EXPECT_EQ(r2.error().kind, ErrorKind::NotFound);
}

// Stores a payload, lets `damage` modify the file bytes, and expects Corrupt with the file gone.
void expectCorruptAfter(const std::function<void(std::vector<uint8_t>&)>& damage, const std::string& what) {
  SCOPED_TRACE(what);
  TempDir dir;
  BlobCache cache(dir.path());
  const auto data = payload(256, 9);
  ASSERT_TRUE(cache.store("lut", kKeyA, data.data(), data.size()).ok());
  const auto path = cache.pathFor("lut", kKeyA);
  auto file = readAll(path);
  damage(file);
  writeRaw(path, file);

  auto r = cache.load("lut", kKeyA);
  ASSERT_FALSE(r.ok()) << "damaged file was returned";
  EXPECT_EQ(r.error().kind, ErrorKind::Corrupt) << r.error().message;
  // Removed, so the next store replaces it and a later load is a clean miss.
  EXPECT_FALSE(fs::exists(path));
  auto again = cache.load("lut", kKeyA);
  ASSERT_FALSE(again.ok());
  EXPECT_EQ(again.error().kind, ErrorKind::NotFound);
  // And the cache recovers: storing again works.
  ASSERT_TRUE(cache.store("lut", kKeyA, data.data(), data.size()).ok());
  auto healed = cache.load("lut", kKeyA);
  ASSERT_TRUE(healed.ok()) << healed.error().message;
  EXPECT_EQ(*healed, data);
}

TEST(BlobCache, TruncatedHeaderIsCorrupt) {
  expectCorruptAfter([](std::vector<uint8_t>& f) { f.resize(10); }, "truncated inside the header");
}

TEST(BlobCache, TruncatedPayloadIsCorrupt) {
  expectCorruptAfter([](std::vector<uint8_t>& f) { ASSERT_FALSE(f.empty()); f.pop_back(); }, "last payload byte cut");
}

TEST(BlobCache, EmptyFileIsCorrupt) {
  expectCorruptAfter([](std::vector<uint8_t>& f) { f.clear(); }, "zero-length file");
}

TEST(BlobCache, AppendedBytesAreCorrupt) {
  expectCorruptAfter([](std::vector<uint8_t>& f) { f.push_back(0); }, "trailing garbage");
}

TEST(BlobCache, FlippedPayloadByteFailsTheChecksum) {
  // The last byte is always payload (the header is fixed-size and comes first).
  expectCorruptAfter([](std::vector<uint8_t>& f) { f.back() ^= 0x01; }, "one bit flipped at the end");
  expectCorruptAfter([](std::vector<uint8_t>& f) { f[f.size() - 200] ^= 0x80; }, "one bit flipped mid-payload");
}

TEST(BlobCache, BadMagicIsCorrupt) {
  expectCorruptAfter([](std::vector<uint8_t>& f) { f[0] = 'X'; }, "magic damaged");
}

TEST(BlobCache, FileOfAnotherKeyIsCorrupt) {
  // A valid file placed under the wrong name (copied, or a hash collision in the name) must not
  // be served for that key.
  TempDir dir;
  BlobCache cache(dir.path());
  const auto data = payload(128, 4);
  ASSERT_TRUE(cache.store("lut", kKeyA, data.data(), data.size()).ok());
  fs::copy_file(cache.pathFor("lut", kKeyA), cache.pathFor("lut", kKeyB));
  auto r = cache.load("lut", kKeyB);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().kind, ErrorKind::Corrupt);
  EXPECT_FALSE(fs::exists(cache.pathFor("lut", kKeyB)));
  // The original is unaffected.
  auto a = cache.load("lut", kKeyA);
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(*a, data);
}

TEST(BlobCache, ConcurrentStoresOfTheSameKeyAlwaysLeaveALoadableFile) {
  // Two writers race on one key while a reader loads it: every load must be a miss (nothing
  // written yet) or one writer's complete payload; never Corrupt, never a mix.
  TempDir dir;
  BlobCache cache(dir.path());
  const auto a = payload(64 * 1024, 1);
  const auto b = payload(48 * 1024, 2);  // different sizes too, so a mix would show
  constexpr int kIterations = 150;
  std::atomic<int> storeFailures{0}, badLoads{0}, goodLoads{0};
  std::atomic<bool> done{false};
  std::string firstBad;
  std::atomic<bool> haveFirstBad{false};

  auto writer = [&](const std::vector<uint8_t>& data) {
    for (int i = 0; i < kIterations; ++i)
      if (!cache.store("race", kKeyA, data.data(), data.size()).ok()) ++storeFailures;
  };
  auto reader = [&] {
    while (!done.load()) {
      auto r = cache.load("race", kKeyA);
      if (r.ok()) {
        if (*r == a || *r == b)
          ++goodLoads;
        else
          ++badLoads;
      } else if (r.error().kind != ErrorKind::NotFound) {
        ++badLoads;
        if (!haveFirstBad.exchange(true)) firstBad = r.error().message;
      }
    }
  };
  std::thread r1(reader);
  std::thread w1(writer, std::cref(a)), w2(writer, std::cref(b));
  w1.join();
  w2.join();
  done = true;
  r1.join();

  EXPECT_EQ(storeFailures.load(), 0);
  EXPECT_EQ(badLoads.load(), 0) << firstBad;
  auto final = cache.load("race", kKeyA);
  ASSERT_TRUE(final.ok()) << final.error().message;
  EXPECT_TRUE(*final == a || *final == b);
  // No temp file survived either writer.
  EXPECT_EQ(listDir(dir.path()), std::vector<std::string>{cache.pathFor("race", kKeyA).filename().string()});
}

// Sets or unsets environment variables for one test and restores the previous values.
class EnvGuard {
 public:
  explicit EnvGuard(std::vector<std::string> names) {
    for (auto& n : names) {
      const char* v = std::getenv(n.c_str());
      saved_.push_back({n, v ? std::optional<std::string>(v) : std::nullopt});
    }
  }
  ~EnvGuard() {
    for (const auto& [n, v] : saved_) {
      if (v)
        ::setenv(n.c_str(), v->c_str(), 1);
      else
        ::unsetenv(n.c_str());
    }
  }
  EnvGuard(const EnvGuard&) = delete;
  EnvGuard& operator=(const EnvGuard&) = delete;
  static void set(const char* n, const char* v) { ASSERT_EQ(::setenv(n, v, 1), 0); }
  static void unset(const char* n) { ASSERT_EQ(::unsetenv(n), 0); }

 private:
  std::vector<std::pair<std::string, std::optional<std::string>>> saved_;
};

class ResolveDir : public ::testing::Test {
 protected:
  EnvGuard env_{{"CUMULUS_CACHE_DIR", "XDG_CACHE_HOME", "HOME"}};
  void SetUp() override {
    EnvGuard::set("CUMULUS_CACHE_DIR", "/env/cumulus-cache");
    EnvGuard::set("XDG_CACHE_HOME", "/xdg");
    EnvGuard::set("HOME", "/home/someone");
  }
};

TEST_F(ResolveDir, ExplicitOverrideWinsOverEverything) {
  EXPECT_EQ(BlobCache::resolveDir("/explicit/dir"), fs::path("/explicit/dir"));
}

TEST_F(ResolveDir, CumulusCacheDirWinsOverXdgAndHome) {
  EXPECT_EQ(BlobCache::resolveDir(), fs::path("/env/cumulus-cache"));
  EXPECT_EQ(BlobCache::resolveDir(""), fs::path("/env/cumulus-cache"));  // empty override = none
}

TEST_F(ResolveDir, XdgCacheHomeWinsOverHome) {
  EnvGuard::unset("CUMULUS_CACHE_DIR");
  EXPECT_EQ(BlobCache::resolveDir(), fs::path("/xdg") / "cumulus");
}

TEST_F(ResolveDir, HomeDotCacheIsTheLastEnvironmentFallback) {
  EnvGuard::unset("CUMULUS_CACHE_DIR");
  EnvGuard::unset("XDG_CACHE_HOME");
  EXPECT_EQ(BlobCache::resolveDir(), fs::path("/home/someone") / ".cache" / "cumulus");
}

TEST_F(ResolveDir, EmptyVariablesCountAsUnset) {
  // `CUMULUS_CACHE_DIR= cumulus ...` must not make the cache the current directory.
  EnvGuard::set("CUMULUS_CACHE_DIR", "");
  EnvGuard::set("XDG_CACHE_HOME", "");
  EXPECT_EQ(BlobCache::resolveDir(), fs::path("/home/someone") / ".cache" / "cumulus");
}

TEST_F(ResolveDir, WithoutAnyVariableFallsBackToTheWorkingDirectory) {
  EnvGuard::unset("CUMULUS_CACHE_DIR");
  EnvGuard::unset("XDG_CACHE_HOME");
  EnvGuard::unset("HOME");
  EXPECT_EQ(BlobCache::resolveDir(), fs::path(".cumulus-cache"));
}

}  // namespace

// ---- process-wide allocation settings (common/memory.hpp)

// A frame-sized block (1280 x 720 RGBA float, 14.7 MB) comes from the heap once the setting is
// made: glibc's default (a 128 KB threshold, raised only by frees) maps it afresh.
TEST(Memory, AFrameSizedBlockComesFromTheHeap) {
#if !defined(__GLIBC__)
  GTEST_SKIP() << "the setting is glibc's";
#else
  ASSERT_TRUE(keepLargeAllocationsInTheHeap());
  const size_t mappedBefore = mallinfo2().hblkhd;
  std::vector<float> frame(size_t(1280) * 720 * 4, 1.0f);
  EXPECT_EQ(mallinfo2().hblkhd, mappedBefore) << "the block was mapped (" << frame.size() * sizeof(float) << " bytes)";
#endif
}
