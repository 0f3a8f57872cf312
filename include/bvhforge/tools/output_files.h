// bvhforge tools: output files that appear whole or not at all, and output paths checked before
// any work starts. Every file is written to a temporary file in its destination's folder, flushed
// to disk and renamed into place only when complete; failures throw WriteError (bvhforge/error.h)
// naming the file and the system's reason, and leave no partial file behind.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace bvhforge {

/// Writes `bytes` to `path`, atomically replacing any earlier file.
void write_file_atomically(const std::string& path, const std::string& bytes);

/// Writes several files as one step: every file goes to its temporary first and only when all are
/// complete are they renamed into place, so a failure while writing (a full disk) changes none.
void write_files_atomically(const std::vector<std::pair<std::string, std::string>>& files);

/// Checks that `path` can be written as an output file: not empty, not a folder, in a folder that
/// exists and takes a new file (probed with a temporary file, removed again). `what` names the
/// option or argument in the message (e.g. "--json").
void check_output_file(const std::string& path, const std::string& what);

/// Checks that the folder `dir` takes new files, or, when it does not exist yet, that the nearest
/// folder above it that does takes new entries (nothing is created: a run that fails later leaves
/// no empty folder behind).
void check_output_folder(const std::string& dir, const std::string& what);

/// Creates the folder `dir` and its parents where missing (WriteError naming `what` otherwise).
void create_output_folder(const std::string& dir, const std::string& what);

}  // namespace bvhforge
