#pragma once
// A fakenect recording folder (libfreenect's record / fakenect playback, as
// Debian's libfreenect 0.5.3 reads it): FAKENECT_PATH/INDEX.txt lists one
// file a line, played in that order, each named
//   <type>-<host time, s, printf %f>-<device timestamp, %u>.<ext>
// with type 'd' for depth. A depth file is a one-line header
// "P5 640 480 65535\n" followed by 640 x 480 uint16 FREENECT_DEPTH_11BIT
// values in the recording host's byte order (fakenect copies them as they
// are; little-endian here, not the big-endian of a true PGM). The playback
// sleeps by the differences of the host times and hands each frame's device
// timestamp to the depth callback.

#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace frontel {

struct FakenectEntry {
  char type = 0;           ///< 'd' depth, 'r' RGB, 'a' accelerometer
  double host_time_s = 0;  ///< recording host time, s
  uint32_t timestamp = 0;  ///< device timestamp (Kinect: 60 MHz ticks)
  std::string file;        ///< name inside the folder
};

/// Writes depth frames into a new folder (created; an existing INDEX.txt
/// there is an error, so two recordings never mix).
class FakenectWriter {
 public:
  explicit FakenectWriter(const std::string& dir);

  /// One depth frame: CV_16UC1, 640 x 480, values 0 .. 2047.
  void AddDepth(double host_time_s, uint32_t timestamp, const cv::Mat& raw_11bit);
  int frames() const { return frames_; }

 private:
  std::string dir_;
  std::ofstream index_;
  int frames_ = 0;
};

/// The entries of dir/INDEX.txt; throws std::runtime_error naming the file
/// and line of a missing index or a name not of the form above.
std::vector<FakenectEntry> ReadFakenectIndex(const std::string& dir);

/// A depth file's pixels (CV_16UC1, 640 x 480); throws std::runtime_error
/// naming the file for a bad header, a size other than 640 x 480 x 2 bytes
/// after it, or a value above 2047.
cv::Mat ReadFakenectDepth(const std::string& file);

}  // namespace frontel
