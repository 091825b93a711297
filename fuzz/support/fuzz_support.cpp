#include "fuzz_support.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <set>

#include <google/protobuf/stubs/logging.h>

#include "paonav/common/log.h"

namespace paonav::fuzz {
namespace {

[[noreturn]] void fatal(const std::string& what) {
  std::fprintf(stderr, "fuzz support: %s\n", what.c_str());
  std::abort();
}

struct Scratch {
  std::filesystem::path dir;
  Scratch() {
    std::string base = std::filesystem::is_directory("/dev/shm")
                           ? "/dev/shm"
                           : std::filesystem::temp_directory_path().string();
    std::string templ = base + "/paonav-fuzz-XXXXXX";
    if (!::mkdtemp(templ.data())) fatal("cannot create a scratch directory under " + base);
    dir = templ;
  }
  ~Scratch() {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
};

}  // namespace

const std::filesystem::path& scratchDir() {
  static Scratch s;
  return s.dir;
}

std::filesystem::path writeScratchFile(const std::string& name, std::string_view bytes, unsigned mode) {
  const auto path = scratchDir() / name;
  // Once per directory, not per input: a stat per level of the path is a
  // fifth of a small decoder's execution.
  static std::set<std::filesystem::path> made;
  if (made.insert(path.parent_path()).second) {
    std::error_code ec;
    std::filesystem::create_directories(path.parent_path(), ec);
  }
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  if (fd < 0) fatal("cannot create " + path.string());
  // fchmod, not the open mode: the file may exist from an earlier input with another mode.
  bool ok = ::fchmod(fd, mode) == 0;
  for (size_t done = 0; ok && done < bytes.size();) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    ok = n > 0;
    if (ok) done += static_cast<size_t>(n);
  }
  ::close(fd);
  if (!ok) fatal("cannot write " + path.string());
  return path;
}

std::vector<std::string_view> splitMessages(const uint8_t* data, size_t size, size_t maxMessages) {
  std::vector<std::string_view> out;
  const char* p = reinterpret_cast<const char*>(data);
  while (size > 0 && out.size() < maxMessages) {
    if (size < 2) {
      out.emplace_back(p, size);
      break;
    }
    const size_t n = static_cast<size_t>(static_cast<uint8_t>(p[0])) |
                     static_cast<size_t>(static_cast<uint8_t>(p[1])) << 8;
    p += 2;
    size -= 2;
    const size_t take = n < size ? n : size;
    out.emplace_back(p, take);
    p += take;
    size -= take;
  }
  return out;
}

std::string joinMessages(const std::vector<std::string>& messages) {
  std::string out;
  for (const auto& m : messages) {
    if (m.size() > 0xffff) fatal("a seed message is larger than 65535 bytes");
    out.push_back(static_cast<char>(m.size() & 0xff));
    out.push_back(static_cast<char>(m.size() >> 8));
    out += m;
  }
  return out;
}

void quietLogs() {
  const char* keep = std::getenv("PAONAV_FUZZ_LOG");
  if (keep && std::string_view(keep) == "1") return;
  log::setLevel(log::Level::kOff);
  // libprotobuf logs every string field that is not UTF-8 as an error.
  google::protobuf::SetLogHandler(nullptr);
}

}  // namespace paonav::fuzz
