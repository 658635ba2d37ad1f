// `posefair smooth` over many files: several inputs or a folder, smoothed in parallel into a
// folder of outputs with the same names, with a progress display and a summary table.
#ifndef POSEFAIR_CLIENT_BATCH_COMMAND_H_
#define POSEFAIR_CLIENT_BATCH_COMMAND_H_

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "client/cli_support.h"

namespace posefair {

// Whether `smooth`'s inputs make a batch: more than one, a folder, or --input-list / --share.
bool IsBatch(const Args& a);

// Smooths one file as `posefair smooth` does, with `file_args` (the command's, -o and --report
// set to the file's own); sets `frames` once read; exit code.
using FileSmoother =
    std::function<int(const Args& file_args, const std::string& input, int64_t* frames)>;

// Smooths every input (a folder's regular files, sorted, hidden ones and *.partial left out;
// files as given; then --input-list's lines), or with --share K/N every N-th of them from the
// K-th, into the folder -o under the same names, --jobs at a time (default: one per core;
// through the in-process service or --server, each file a call). --report names a folder
// for one FILE.json each. Progress goes to stderr: a redrawn line on a terminal, one line per
// file otherwise; then a summary table. A failed file is named with its reason and leaves no
// output; exit code 1 if any failed, 2 for a bad command line.
int SmoothFiles(const Args& a, const FileSmoother& smooth);

}  // namespace posefair

#endif  // POSEFAIR_CLIENT_BATCH_COMMAND_H_
