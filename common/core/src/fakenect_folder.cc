#include "frontel/common/fakenect_folder.h"

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include "frontel/common/kinect_depth.h"

namespace frontel {
namespace {

namespace fs = std::filesystem;

constexpr char kDepthHeader[] = "P5 640 480 65535\n";
constexpr size_t kDepthBytes = static_cast<size_t>(kKinectWidth) * kKinectHeight * sizeof(uint16_t);

bool LittleEndianHost() {
  const uint16_t one = 1;
  uint8_t first = 0;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

}  // namespace

FakenectWriter::FakenectWriter(const std::string& dir) : dir_(dir) {
  if (!LittleEndianHost())
    throw std::runtime_error("fakenect recordings are written on little-endian hosts only");
  fs::create_directories(dir_);
  const std::string index = (fs::path(dir_) / "INDEX.txt").string();
  if (fs::exists(index)) throw std::runtime_error(index + " exists: record into a new folder");
  index_.open(index);
  if (!index_) throw std::runtime_error("cannot write " + index);
}

void FakenectWriter::AddDepth(double host_time_s, uint32_t timestamp, const cv::Mat& raw_11bit) {
  if (raw_11bit.type() != CV_16UC1 || raw_11bit.cols != kKinectWidth || raw_11bit.rows != kKinectHeight) {
    throw std::invalid_argument("fakenect depth frames are CV_16UC1 640 x 480");
  }
  char name[96];
  std::snprintf(name, sizeof(name), "d-%f-%u.pgm", host_time_s, timestamp);
  const std::string path = (fs::path(dir_) / name).string();
  std::ofstream out(path, std::ios::binary);
  out.write(kDepthHeader, sizeof(kDepthHeader) - 1);
  const cv::Mat dense = raw_11bit.isContinuous() ? raw_11bit : raw_11bit.clone();
  out.write(reinterpret_cast<const char*>(dense.data), static_cast<std::streamsize>(kDepthBytes));
  if (!out) throw std::runtime_error("error writing " + path);
  index_ << name << '\n';
  index_.flush();
  if (!index_) throw std::runtime_error("error writing " + dir_ + "/INDEX.txt");
  ++frames_;
}

std::vector<FakenectEntry> ReadFakenectIndex(const std::string& dir) {
  const std::string index = (fs::path(dir) / "INDEX.txt").string();
  std::ifstream in(index);
  if (!in) throw std::runtime_error("cannot read " + index + " (not a fakenect recording folder?)");
  std::vector<FakenectEntry> entries;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (line.empty()) continue;
    FakenectEntry e;
    char type = 0;
    double time_s = 0;
    unsigned int timestamp = 0;
    int used = 0;
    if (std::sscanf(line.c_str(), "%c-%lf-%u%n", &type, &time_s, &timestamp, &used) != 3 || used == 0 ||
        (line[used] != '.' && line[used] != '-') || line.find('/') != std::string::npos) {
      throw std::runtime_error(index + ":" + std::to_string(number) + ": '" + line +
                               "' is not <type>-<time>-<timestamp>.<ext>");
    }
    e.type = type;
    e.host_time_s = time_s;
    e.timestamp = timestamp;
    e.file = line;
    entries.push_back(e);
  }
  return entries;
}

cv::Mat ReadFakenectDepth(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + file);
  std::string header;
  std::getline(in, header);
  if (header + "\n" != kDepthHeader) {
    throw std::runtime_error(file + ": header '" + header + "' is not '" +
                             std::string(kDepthHeader, sizeof(kDepthHeader) - 2) + "'");
  }
  cv::Mat depth(kKinectHeight, kKinectWidth, CV_16UC1);
  in.read(reinterpret_cast<char*>(depth.data), static_cast<std::streamsize>(kDepthBytes));
  if (static_cast<size_t>(in.gcount()) != kDepthBytes || in.peek() != std::char_traits<char>::eof()) {
    throw std::runtime_error(file + ": expected exactly " + std::to_string(kDepthBytes) + " bytes of pixels");
  }
  double max_value = 0;
  cv::minMaxLoc(depth, nullptr, &max_value);
  if (max_value > kKinectRawNoValue) {
    throw std::runtime_error(file + ": value " + std::to_string(static_cast<int>(max_value)) +
                             " is over 11 bits");
  }
  return depth;
}

}  // namespace frontel
