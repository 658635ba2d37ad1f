// Reads by the file's size in one call; writes through a partial file and rename(2).
#include "client/file_io.h"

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

namespace {

absl::Status WritePieces(const std::string& path, const absl::string_view* pieces, size_t count) {
  const std::string partial = absl::StrCat(path, ".partial");
  {
    std::ofstream file(partial, std::ios::binary | std::ios::trunc);
    for (size_t i = 0; i < count; ++i) {
      file.write(pieces[i].data(), static_cast<std::streamsize>(pieces[i].size()));
    }
    file.close();
    if (!file) {
      std::remove(partial.c_str());
      return absl::PermissionDeniedError(absl::StrCat("cannot write ", path));
    }
  }
  if (std::rename(partial.c_str(), path.c_str()) != 0) {
    std::remove(partial.c_str());
    return absl::PermissionDeniedError(
        absl::StrCat("cannot write ", path, " (rename from ", partial, " failed)"));
  }
  return absl::OkStatus();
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
