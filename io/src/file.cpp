// SPDX-License-Identifier: MIT
#include "io/file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace glossy::io {
namespace {

const char* KindOf(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

// Opens without blocking (a FIFO with no writer would block a plain open) and checks the kind
// and size on the open descriptor, so the file checked is the file read.
Result<int> OpenChecked(const std::string& path, std::uint64_t max_bytes, std::string_view what,
                        std::uint64_t* size) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    return Status::Error(err == ENOENT ? ErrorCode::kNotFound : ErrorCode::kIoError,
                         "%s: cannot open %.*s file (%s)", path.c_str(),
                         static_cast<int>(what.size()), what.data(), std::strerror(err));
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const int err = errno;
    ::close(fd);
    return Status::Error(ErrorCode::kIoError, "%s: cannot stat (%s)", path.c_str(),
                         std::strerror(err));
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd);
    return Status::Error(ErrorCode::kInvalidArgument, "%s: is %s, not a %.*s file", path.c_str(),
                         KindOf(st.st_mode), static_cast<int>(what.size()), what.data());
  }
  const auto bytes = static_cast<std::uint64_t>(st.st_size);
  if (bytes > max_bytes) {
    ::close(fd);
    return Status::Error(
        ErrorCode::kCapacityExceeded, "%s: %llu bytes exceeds the %llu-byte limit for a %.*s file",
        path.c_str(), static_cast<unsigned long long>(bytes),
        static_cast<unsigned long long>(max_bytes), static_cast<int>(what.size()), what.data());
  }
  // Regular files ignore O_NONBLOCK, but clear it so stdio sees an ordinary descriptor.
  const int flags = ::fcntl(fd, F_GETFL);
  if (flags >= 0) (void)::fcntl(fd, F_SETFL, flags & ~O_NONBLOCK);
  *size = bytes;
  return fd;
}

}  // namespace

Result<std::FILE*> OpenRegularFile(const std::string& path, std::uint64_t max_bytes,
                                   std::string_view what) {
  std::uint64_t size = 0;
  Result<int> fd = OpenChecked(path, max_bytes, what, &size);
  if (!fd.ok()) return fd.status();
  std::FILE* f = ::fdopen(*fd, "rb");
  if (f == nullptr) {
    const int err = errno;
    ::close(*fd);
    return Status::Error(ErrorCode::kIoError, "%s: cannot open (%s)", path.c_str(),
                         std::strerror(err));
  }
  return f;
}

Result<std::string> ReadRegularFile(const std::string& path, std::uint64_t max_bytes,
                                    std::string_view what) {
  std::uint64_t size = 0;
  Result<int> fd = OpenChecked(path, max_bytes, what, &size);
  if (!fd.ok()) return fd.status();
  std::string text;
  text.resize(static_cast<std::size_t>(size));
  std::size_t done = 0;
  // A file that grows while read is cut at its size when opened; one that shrinks ends early.
  while (done < text.size()) {
    const ssize_t n = ::read(*fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int err = errno;
      ::close(*fd);
      return Status::Error(ErrorCode::kIoError, "%s: read error at byte %zu (%s)", path.c_str(),
                           done, std::strerror(err));
    }
    if (n == 0) break;
    done += static_cast<std::size_t>(n);
  }
  ::close(*fd);
  text.resize(done);
  return text;
}

std::string Abbreviate(std::string_view text, std::size_t max_chars) {
  if (text.size() <= max_chars) return std::string(text);
  std::size_t cut = max_chars;
  // Do not cut inside a UTF-8 sequence.
  while (cut > 0 && (static_cast<unsigned char>(text[cut]) & 0xC0) == 0x80) --cut;
  return std::string(text.substr(0, cut)) + "... (" + std::to_string(text.size()) + " bytes)";
}

}  // namespace glossy::io
