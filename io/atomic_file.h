#pragma once
// Atomic output: the text is written to "<path>.tmp.<host>.<pid>" and
// renamed over <path>, so a reader (or a batch resumed after kill -9) sees
// either the old file or the whole new one, never a partial file. The
// temporary is fsync'ed before the rename, so after a crash of the machine
// too the name holds the old bytes or the new ones.
#include <string>

namespace tessera {

// @throws std::runtime_error naming the path when writing or renaming fails.
void WriteFileAtomically(const std::string& path, const std::string& contents);

// The temporary WriteFileAtomically uses for `path` in this process.
std::string AtomicTemporaryPath(const std::string& path);

// Removes the temporaries that writers killed mid-write (kill -9, a node
// lost) left in `dir` (not its subfolders): files named
// "<name>.tmp.<host>.<pid>" whose host is this one and whose process no
// longer exists. Temporaries of live processes and of other hosts (a
// cluster's shared folder) are kept. Returns how many were removed; a
// missing folder has none.
int RemoveOrphanedTemporaries(const std::string& dir);

// The whole file as bytes; empty when it does not exist or cannot be read
// (callers check existence where a missing file matters).
std::string ReadFileText(const std::string& path);

// Creates the directory and its parents (like mkdir -p).
void MakeDirectories(const std::string& path);

// Whether `name` can be one component of an output path as it is (a
// specimen's or a trial's name becomes a folder or file name under --out):
// letters, digits, '.', '_', '+' and '-', not starting with '.', 1 to 100
// characters, so that no name reaches outside the output folder.
bool IsPortableFileName(const std::string& name);
// The rule above in words, for error messages.
extern const char kPortableFileNameRule[];

}  // namespace tessera
