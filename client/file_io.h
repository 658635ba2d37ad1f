// Whole files in and out for the file formats: one read of the file's size, and writes that
// leave the whole file or none (written beside its name, then renamed).
#ifndef POSEFAIR_CLIENT_FILE_IO_H_
#define POSEFAIR_CLIENT_FILE_IO_H_

#include <cstdio>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/match.h"
#include "absl/strings/string_view.h"

namespace posefair {

// The UTF-8 byte-order mark that spreadsheets and Windows editors put before a text's first
// line: the readers skip it, and a file written back keeps it.
inline constexpr char kUtf8ByteOrderMark[] = "\xEF\xBB\xBF";

// The bytes of a byte-order mark at the start of `text`: 3, or 0 when it has none.
inline size_t ByteOrderMarkSize(absl::string_view text) {
  return absl::StartsWith(text, kUtf8ByteOrderMark) ? sizeof(kUtf8ByteOrderMark) - 1 : 0;
}

// NotFound when the file cannot be opened, Internal when it cannot be read.
absl::StatusOr<std::string> ReadWholeFile(const std::string& path);

// A file's bytes, read-only: a regular file mapped from the page cache (no copy, no freshly
// zeroed pages), or a text held (what is not a regular file is read whole).
//
// Example:
//   absl::StatusOr<FileBytes> bytes = FileBytes::Read("capture.txt");
//   if (bytes.ok()) Parse(bytes->view());
class FileBytes {
 public:
  FileBytes() = default;
  explicit FileBytes(std::string text) : owned_(std::move(text)) {}
  static absl::StatusOr<FileBytes> Read(const std::string& path);
  FileBytes(FileBytes&& other) noexcept;
  FileBytes& operator=(FileBytes&& other) noexcept;
  FileBytes(const FileBytes&) = delete;
  FileBytes& operator=(const FileBytes&) = delete;
  ~FileBytes();

  absl::string_view view() const {
    return mapped_ != nullptr ? absl::string_view(mapped_, size_) : absl::string_view(owned_);
  }

 private:
  std::string owned_;
  const char* mapped_ = nullptr;  // the mapping, or null when owned_ holds the bytes
  size_t size_ = 0;
};

// A file written in consecutive parts to PATH.partial and renamed to `path` by Commit(); a
// writer destroyed before Commit() removes the partial file, so no half-written file remains.
// Through a symbolic link the file it names is replaced (the link stays); a path that is not a
// regular file (a device such as /dev/null, a FIFO) is written in place.
class AtomicFileWriter {
 public:
  static absl::StatusOr<AtomicFileWriter> Open(const std::string& path);
  AtomicFileWriter(AtomicFileWriter&& other) noexcept;
  AtomicFileWriter& operator=(AtomicFileWriter&&) = delete;
  ~AtomicFileWriter();
  absl::Status Append(absl::string_view text);
  absl::Status Commit();

 private:
  AtomicFileWriter(std::string path, std::string target, std::string partial, std::FILE* file)
      : path_(std::move(path)), target_(std::move(target)), partial_(std::move(partial)),
        file_(file) {}
  std::string path_;     // as the caller named it, for messages
  std::string target_;   // what Commit() renames onto: path_ through any symbolic link
  std::string partial_;  // written until Commit(); empty when writing in place
  std::FILE* file_ = nullptr;
};

// Writes `text` to PATH.partial and renames it to `path`; on failure removes the partial file
// and says which step failed.
absl::Status WriteFileAtomically(const std::string& path, absl::string_view text);
// The same for a text in consecutive pieces.
absl::Status WriteFileAtomically(const std::string& path, const std::vector<std::string>& pieces);

}  // namespace posefair

#endif  // POSEFAIR_CLIENT_FILE_IO_H_
