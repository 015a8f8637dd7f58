// Writing a file so that readers see the old content or the new, never a torn mix: a temporary
// file in the same folder, fsync, rename over the target, fsync of the folder. A writer killed
// inside that window leaves its temporary file "<path>.tmp.<pid>.<n>"; the next write of the
// same path removes it.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

namespace dtt {

// Writes the parts one after the other as `path`. Throws std::runtime_error whose what() starts
// with the path and says what failed; the temporary file is removed on failure.
void writeFileAtomically(const std::string& path, const std::vector<const std::vector<char>*>& parts);

// Removes the temporary files of `path` left by writers that are gone: the pid in the name is no
// live process and no one holds the file's lock. Returns how many it removed. Called by every
// write; never throws.
int removeStaleTemporaries(const std::string& path);

}  // namespace dtt
