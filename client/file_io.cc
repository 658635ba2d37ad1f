// Reads by the file's size in one call or maps it; writes through a partial file and rename(2).
#include "client/file_io.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>

#include "absl/strings/str_cat.h"

namespace posefair {
namespace {

// "cannot VERB PATH: REASON" from errno as the failing call left it: NotFound for a path that is
// not there, PermissionDenied for one that may not be used, ResourceExhausted for a full disk.
absl::Status FileError(absl::string_view verb, const std::string& path, int error) {
  const std::string message = absl::StrCat("cannot ", verb, " ", path, ": ", strerror(error));
  switch (error) {
    case ENOENT:
    case ENOTDIR:
      return absl::NotFoundError(message);
    case EACCES:
    case EPERM:
    case EROFS:
      return absl::PermissionDeniedError(message);
    case ENOSPC:
    case EDQUOT:
      return absl::ResourceExhaustedError(message);
    default:
      return absl::InternalError(message);
  }
}

absl::Status WriteError(const std::string& path, int error) {
  return FileError("write", path, error);
}

}  // namespace

absl::StatusOr<std::string> ReadWholeFile(const std::string& path) {
  const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return FileError("open", path, errno);
  // Read to the end, not to a size: a pipe, a FIFO or /dev/stdin has none and cannot seek.
  std::string text;
  struct stat info {};
  if (fstat(fd, &info) == 0 && S_ISREG(info.st_mode)) text.reserve(info.st_size);
  constexpr size_t kChunk = 1 << 16;
  while (true) {
    const size_t used = text.size();
    text.resize(used + kChunk);
    const ssize_t got = read(fd, text.data() + used, kChunk);
    if (got < 0 && errno == EINTR) {
      text.resize(used);
      continue;
    }
    if (got < 0) {
      const int error = errno;
      close(fd);
      return FileError("read", path, error);
    }
    text.resize(used + static_cast<size_t>(got));
    if (got == 0) break;
  }
  close(fd);
  return text;
}

absl::StatusOr<FileBytes> FileBytes::Read(const std::string& path) {
  const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return FileError("open", path, errno);
  struct stat info {};
  FileBytes bytes;
  if (fstat(fd, &info) == 0 && S_ISREG(info.st_mode) && info.st_size > 0) {
    void* map = mmap(nullptr, static_cast<size_t>(info.st_size), PROT_READ,
                     MAP_PRIVATE | MAP_POPULATE, fd, 0);
    if (map != MAP_FAILED) {
      bytes.mapped_ = static_cast<const char*>(map);
      bytes.size_ = static_cast<size_t>(info.st_size);
    }
  }
  close(fd);
  if (bytes.mapped_ != nullptr) return bytes;
  absl::StatusOr<std::string> text = ReadWholeFile(path);  // a pipe, an empty file
  if (!text.ok()) return text.status();
  return FileBytes(*std::move(text));
}

FileBytes::FileBytes(FileBytes&& other) noexcept
    : owned_(std::move(other.owned_)), mapped_(other.mapped_), size_(other.size_) {
  other.mapped_ = nullptr;
  other.size_ = 0;
}

FileBytes& FileBytes::operator=(FileBytes&& other) noexcept {
  if (this != &other) {
    if (mapped_ != nullptr) munmap(const_cast<char*>(mapped_), size_);
    owned_ = std::move(other.owned_);
    mapped_ = other.mapped_;
    size_ = other.size_;
    other.mapped_ = nullptr;
    other.size_ = 0;
  }
  return *this;
}

FileBytes::~FileBytes() {
  if (mapped_ != nullptr) munmap(const_cast<char*>(mapped_), size_);
}

absl::StatusOr<AtomicFileWriter> AtomicFileWriter::Open(const std::string& path) {
  struct stat info {};
  if (stat(path.c_str(), &info) == 0 && !S_ISREG(info.st_mode)) {
    // A device, a pipe or a socket (-o /dev/null, a FIFO): written in place, never replaced.
    std::FILE* file = std::fopen(path.c_str(), "wb");
    if (file == nullptr) return WriteError(path, errno);
    return AtomicFileWriter(path, "", "", file);
  }
  // Through a symbolic link, the file it names is replaced and the link kept.
  std::string target = path;
  if (char* real = realpath(path.c_str(), nullptr); real != nullptr) {
    target = real;
    free(real);
  }
  std::string partial = absl::StrCat(target, ".partial");
  std::FILE* file = std::fopen(partial.c_str(), "wb");
  if (file == nullptr) return WriteError(path, errno);
  return AtomicFileWriter(path, std::move(target), std::move(partial), file);
}

AtomicFileWriter::AtomicFileWriter(AtomicFileWriter&& other) noexcept
    : path_(std::move(other.path_)),
      target_(std::move(other.target_)),
      partial_(std::move(other.partial_)),
      file_(other.file_) {
  other.file_ = nullptr;
}

AtomicFileWriter::~AtomicFileWriter() {
  if (file_ == nullptr) return;
  std::fclose(file_);
  if (!partial_.empty()) std::remove(partial_.c_str());
}

absl::Status AtomicFileWriter::Append(absl::string_view text) {
  if (file_ == nullptr) return absl::FailedPreconditionError("the file is closed");
  if (std::fwrite(text.data(), 1, text.size(), file_) != text.size()) {
    return WriteError(path_, errno);
  }
  return absl::OkStatus();
}

absl::Status AtomicFileWriter::Commit() {
  std::FILE* file = file_;
  file_ = nullptr;
  if (file == nullptr) return absl::FailedPreconditionError("the file is closed");
  const int closed = std::fclose(file);
  const int error = errno;
  if (partial_.empty()) return closed == 0 ? absl::OkStatus() : WriteError(path_, error);
  if (closed != 0) {
    std::remove(partial_.c_str());
    return WriteError(path_, error);
  }
  if (std::rename(partial_.c_str(), target_.c_str()) != 0) {
    const int rename_error = errno;
    std::remove(partial_.c_str());
    return WriteError(path_, rename_error);
  }
  return absl::OkStatus();
}

namespace {

absl::Status WritePieces(const std::string& path, const absl::string_view* pieces, size_t count) {
  absl::StatusOr<AtomicFileWriter> writer = AtomicFileWriter::Open(path);
  if (!writer.ok()) return writer.status();
  for (size_t i = 0; i < count; ++i) {
    if (absl::Status s = writer->Append(pieces[i]); !s.ok()) return s;
  }
  return writer->Commit();
}

}  // namespace

absl::Status WriteFileAtomically(const std::string& path, absl::string_view text) {
  return WritePieces(path, &text, 1);
}

absl::Status WriteFileAtomically(const std::string& path, const std::vector<std::string>& pieces) {
  const std::vector<absl::string_view> views(pieces.begin(), pieces.end());
  return WritePieces(path, views.data(), views.size());
}

}  // namespace posefair
