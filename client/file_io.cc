// Reads by the file's size in one call or maps it; writes through a partial file and rename(2).
#include "client/file_io.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>

#include "absl/strings/str_cat.h"

namespace posefair {

absl::StatusOr<std::string> ReadWholeFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open ", path));
  const std::streamoff size = in.tellg();
  std::string text;
  if (size > 0) {
    text.resize(static_cast<size_t>(size));
    in.seekg(0);
    in.read(text.data(), size);
    if (in.gcount() != size) return absl::InternalError(absl::StrCat("cannot read ", path));
  }
  return text;
}

absl::StatusOr<FileBytes> FileBytes::Read(const std::string& path) {
  const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return absl::NotFoundError(absl::StrCat("cannot open ", path));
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
  std::FILE* file = std::fopen(absl::StrCat(path, ".partial").c_str(), "wb");
  if (file == nullptr) return absl::PermissionDeniedError(absl::StrCat("cannot write ", path));
  return AtomicFileWriter(path, file);
}

AtomicFileWriter::AtomicFileWriter(AtomicFileWriter&& other) noexcept
    : path_(std::move(other.path_)), file_(other.file_) {
  other.file_ = nullptr;
}

AtomicFileWriter::~AtomicFileWriter() {
  if (file_ == nullptr) return;
  std::fclose(file_);
  std::remove(absl::StrCat(path_, ".partial").c_str());
}

absl::Status AtomicFileWriter::Append(absl::string_view text) {
  if (file_ == nullptr) return absl::FailedPreconditionError("the file is closed");
  if (std::fwrite(text.data(), 1, text.size(), file_) != text.size()) {
    return absl::PermissionDeniedError(absl::StrCat("cannot write ", path_));
  }
  return absl::OkStatus();
}

absl::Status AtomicFileWriter::Commit() {
  const std::string partial = absl::StrCat(path_, ".partial");
  std::FILE* file = file_;
  file_ = nullptr;
  if (file == nullptr || std::fclose(file) != 0) {
    std::remove(partial.c_str());
    return absl::PermissionDeniedError(absl::StrCat("cannot write ", path_));
  }
  if (std::rename(partial.c_str(), path_.c_str()) != 0) {
    std::remove(partial.c_str());
    return absl::PermissionDeniedError(
        absl::StrCat("cannot write ", path_, " (rename from ", partial, " failed)"));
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
