// The sheriff's --output-dir: one log file per command, names from the bus
// kept inside the folder, pieces appended in order.

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>

#include "frontel/procman/output_logs.h"

namespace frontel::procman {
namespace {

namespace fs = std::filesystem;

std::string Read(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

class OutputLogsTest : public ::testing::Test {
 protected:
  OutputLogsTest() : dir_(fs::temp_directory_path() / ("output_logs_" + std::to_string(getpid()))) {}
  ~OutputLogsTest() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(OutputLogsTest, EachCommandAppendsToItsOwnFileInOrder) {
  OutputLogs logs((dir_ / "logs").string());
  logs.Write("lab", "tsdf", "OBSERVE 1: fr");
  logs.Write("lab", "map", "serving\n");
  logs.Write("lab", "tsdf", "ames\nOBSERVE 2\n");
  logs.Write("lab", "", "deputy lab up\n");
  EXPECT_EQ(Read((dir_ / "logs/tsdf.log").string()), "OBSERVE 1: frames\nOBSERVE 2\n");
  EXPECT_EQ(Read((dir_ / "logs/map.log").string()), "serving\n");
  EXPECT_EQ(Read((dir_ / "logs/deputy-lab.log").string()), "deputy lab up\n");

  // A second sheriff on the same folder appends (a resumed run keeps its logs).
  OutputLogs again((dir_ / "logs").string());
  again.Write("lab", "map", "again\n");
  EXPECT_EQ(Read((dir_ / "logs/map.log").string()), "serving\nagain\n");
}

TEST_F(OutputLogsTest, NamesOffTheBusStayInsideTheFolder) {
  // The logs one level down, so that the folder above is this test's own
  // (the system's temp folder may hold an x.log of anyone's).
  const std::string logs_dir = (dir_ / "logs").string();
  OutputLogs logs(logs_dir);
  EXPECT_EQ(logs.PathFor("lab", "../../etc/passwd"), logs_dir + "/.._.._etc_passwd.log");
  EXPECT_EQ(logs.PathFor("a/b", ""), logs_dir + "/deputy-a_b.log");
  EXPECT_EQ(logs.PathFor("lab", ".."), logs_dir + "/_.log");
  logs.Write("lab", "../x", "kept\n");
  EXPECT_EQ(Read(logs_dir + "/.._x.log"), "kept\n");
  EXPECT_FALSE(fs::exists(dir_ / "x.log"));
}

TEST_F(OutputLogsTest, AFolderThatCannotBeMadeIsNamed) {
  fs::create_directories(dir_);
  std::ofstream(dir_ / "file") << "x";
  try {
    OutputLogs logs((dir_ / "file/logs").string());
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("--output-dir " + (dir_ / "file/logs").string()), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace frontel::procman
