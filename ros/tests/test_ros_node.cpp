#include <gtest/gtest.h>
TEST(RosNode, Placeholder) {}
