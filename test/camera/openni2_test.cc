// The OpenNI2 driver without a device, through the real OpenNI2 library:
// what enumeration finds nothing says, a bad .oni file, the unit of each
// depth pixel format and the focal length from the field of view. Streaming
// from a device or a .oni file is not tested here (no device, and OpenNI2
// records .oni files only from a device stream).

#include <gtest/gtest.h>

#include <OpenNI.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "frontel/camera/camera_params.h"
#include "frontel/camera/openni2_device.h"

namespace frontel::camera {
namespace {

TEST(OpenNi2, DepthUnitsOfThePixelFormats) {
  EXPECT_EQ(OpenNi2DepthUnitMetres(openni::PIXEL_FORMAT_DEPTH_1_MM), 0.001);
  EXPECT_EQ(OpenNi2DepthUnitMetres(openni::PIXEL_FORMAT_DEPTH_100_UM), 0.0001);
  try {
    OpenNi2DepthUnitMetres(openni::PIXEL_FORMAT_SHIFT_9_2);
    FAIL() << "a shift format has no metric unit";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("shift_9_2"), std::string::npos) << e.what();
  }
  EXPECT_THROW(OpenNi2DepthUnitMetres(openni::PIXEL_FORMAT_RGB888), std::invalid_argument);
}

TEST(OpenNi2, FocalLengthFromTheFieldOfView) {
  // A Kinect v1 / Xtion depth stream reports HFOV 1.0226 rad (58.6°) at 640 px.
  EXPECT_NEAR(FocalLengthFromFov(640, 1.0226), 320.0 / std::tan(0.5113), 1e-9);
  EXPECT_NEAR(FocalLengthFromFov(640, M_PI / 2), 320.0, 1e-9);
  EXPECT_THROW(FocalLengthFromFov(640, 0.0), std::invalid_argument);
  EXPECT_THROW(FocalLengthFromFov(640, NAN), std::invalid_argument);
}

TEST(OpenNi2, NoDeviceIsAClearError) {
  CameraParams params;
  params.driver = "openni2";
  try {
    OpenDevice(params);
    FAIL() << "opened a device on a machine without one";
  } catch (const NoDeviceError& e) {
    EXPECT_NE(std::string(e.what()).find("OpenNI2 found no device"), std::string::npos) << e.what();
  }
  params.openni2.uri = "1d27/0601@3/7";  // a device URI that is not there
  EXPECT_THROW(OpenDevice(params), NoDeviceError);
}

TEST(OpenNi2, MissingOrBrokenOniFilesAreNamed) {
  CameraParams params;
  params.driver = "openni2";
  const std::string missing = testing::TempDir() + "/openni2_test_missing.oni";
  std::filesystem::remove(missing);
  params.openni2.uri = missing;
  try {
    OpenDevice(params);
    FAIL() << "opened a missing file";
  } catch (const NoDeviceError& e) {
    EXPECT_NE(std::string(e.what()).find(missing), std::string::npos) << e.what();
  }
  const std::string broken = testing::TempDir() + "/openni2_test_broken.oni";
  std::ofstream(broken) << "not an ONI file";
  params.openni2.uri = broken;
  EXPECT_THROW(OpenDevice(params), NoDeviceError);
}

}  // namespace
}  // namespace frontel::camera
