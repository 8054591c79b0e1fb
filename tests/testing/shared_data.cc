#include "tests/testing/shared_data.h"

#include <cstdlib>
#include <fstream>

namespace mocap::testing {

std::string SharedDataDir() {
  if (const char* dir = std::getenv("MOCAP_SHARED_DATA"); dir != nullptr && dir[0] != '\0') {
    return dir;
  }
  return std::string(MOCAP_SOURCE_DIR) + "/../shared/data";
}

std::optional<std::string> SharedDataFile(const std::string& relative_path) {
  std::string path = SharedDataDir() + "/" + relative_path;
  if (!std::ifstream(path).good()) return std::nullopt;
  return path;
}

}  // namespace mocap::testing
