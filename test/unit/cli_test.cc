#include <gtest/gtest.h>

#include "frontel/common/cli.h"

namespace frontel {
namespace {

CommandLine Parse(std::vector<std::string> words, std::set<std::string> flags = {"verbose"}) {
  static std::vector<std::string> storage;
  storage = std::move(words);
  static std::vector<char*> argv;
  argv.clear();
  for (auto& w : storage) argv.push_back(w.data());
  return CommandLine(static_cast<int>(argv.size()), argv.data(), 1, std::move(flags));
}

TEST(CommandLine, ReadsOptionsFlagsAndPositionals) {
  auto args = Parse({"prog", "run", "--count", "5", "--rate=2.5", "--verbose", "file"});
  EXPECT_EQ(args.Int("count", 0), 5);
  EXPECT_EQ(args.Double("rate", 0), 2.5);
  EXPECT_TRUE(args.Flag("verbose"));
  EXPECT_EQ(args.String("name", "x"), "x");
  EXPECT_EQ(args.positional(), (std::vector<std::string>{"run", "file"}));
  EXPECT_NO_THROW(args.Finish());
}

TEST(CommandLine, RejectsBadInput) {
  EXPECT_THROW(Parse({"prog", "--count"}), std::invalid_argument);
  EXPECT_THROW(Parse({"prog", "--verbose=1"}), std::invalid_argument);
  auto bad_number = Parse({"prog", "--count", "5x", "--rate", "nan"});
  EXPECT_THROW(bad_number.Int("count", 0), std::invalid_argument);
  EXPECT_THROW(bad_number.Double("rate", 0), std::invalid_argument);
  auto unknown = Parse({"prog", "--cuont", "5"});
  unknown.Int("count", 0);
  EXPECT_THROW(unknown.Finish(), std::invalid_argument);
}

}  // namespace
}  // namespace frontel
