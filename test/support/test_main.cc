#include <gtest/gtest.h>

#include "frontel/common/log.h"

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  frontel::log::SetProcessName("test");
  return RUN_ALL_TESTS();
}
