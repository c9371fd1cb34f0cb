// Compiled into the `seqloc` program when ROS is built: bag drives ("drive.bag:/topic") for
// build-map, map add, localize, eval and calibrate (io/recorded_drive.hpp).
#include "ros/bag_drive.hpp"

namespace {

const bool registered = [] {
  seqloc::ros1::register_bag_reader();
  return true;
}();

}  // namespace
