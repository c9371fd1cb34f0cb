// Pose CSVs (maps/positions.hpp): frame or timestamp column, x/y or lat/lon.
#include "fuzz_util.hpp"
#include "maps/positions.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace seqloc;
  const std::string path = fuzz::write_input("poses.csv", data, size);
  fuzz::expect_only_seqloc_errors([&] {
    const PoseTable t = read_pose_table(path);
    std::vector<std::size_t> frames = {0, 1, 2, 5, 1000};
    poses_for_frames(t, frames, {}, 1001);
  });
  return 0;
}
