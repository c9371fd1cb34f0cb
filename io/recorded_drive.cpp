#include "io/recorded_drive.hpp"

#include <algorithm>
#include <mutex>
#include <vector>

namespace seqloc {

namespace {

std::mutex& registry_mutex() {
  static std::mutex m;
  return m;
}

std::vector<RecordedDriveReader>& registry() {
  static std::vector<RecordedDriveReader> readers;
  return readers;
}

}  // namespace

void register_recorded_drive_reader(RecordedDriveReader reader) {
  std::lock_guard<std::mutex> lock(registry_mutex());
  auto& r = registry();
  r.erase(std::remove_if(r.begin(), r.end(),
                         [&](const RecordedDriveReader& x) { return x.name == reader.name; }),
          r.end());
  r.push_back(std::move(reader));
}

const RecordedDriveReader* find_recorded_drive_reader(const std::string& path) {
  std::lock_guard<std::mutex> lock(registry_mutex());
  for (const auto& r : registry())
    if (r.claims(path)) return &r;
  return nullptr;
}

std::string unclaimed_recording_problem(const std::string& path) {
  const bool bag = path.find(".bag:") != std::string::npos ||
                   (path.size() >= 4 && path.compare(path.size() - 4, 4, ".bag") == 0);
  if (!bag) return "";
  return "a ROS bag, but this seqloc was built without ROS 1 (install the packages of "
         "scripts/setup.sh and build again)";
}

}  // namespace seqloc
