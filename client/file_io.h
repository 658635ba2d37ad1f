// Whole files in and out for the file formats: one read of the file's size, and writes that
// leave the whole file or none (written beside its name, then renamed).
#ifndef POSEFAIR_CLIENT_FILE_IO_H_
#define POSEFAIR_CLIENT_FILE_IO_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace posefair {

// NotFound when the file cannot be opened, Internal when it cannot be read.
absl::StatusOr<std::string> ReadWholeFile(const std::string& path);

// Writes `text` to PATH.partial and renames it to `path`; on failure removes the partial file
// and says which step failed.
absl::Status WriteFileAtomically(const std::string& path, absl::string_view text);
// The same for a text in consecutive pieces.
absl::Status WriteFileAtomically(const std::string& path, const std::vector<std::string>& pieces);

}  // namespace posefair

#endif  // POSEFAIR_CLIENT_FILE_IO_H_
