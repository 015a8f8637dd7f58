// Writing a file so that readers see the old content or the new, never a torn mix: a temporary
// file in the same folder, fsync, rename over the target, fsync of the folder.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

namespace dtt {

// Writes the parts one after the other as `path`. Throws std::runtime_error whose what() starts
// with the path and says what failed; the temporary file is removed on failure.
void writeFileAtomically(const std::string& path, const std::vector<const std::vector<char>*>& parts);

}  // namespace dtt
