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
  EXPECT_EQ(args.Positional(2, 2, "two words"), (std::vector<std::string>{"run", "file"}));
  EXPECT_NO_THROW(args.Finish());
}

TEST(CommandLine, RefusesStrayArgumentsUnlessAskedFor) {
  auto stray = Parse({"prog", "--count", "5", "bogus"});
  stray.Int("count", 0);
  try {
    stray.Finish();
    FAIL() << "a positional argument nobody asked for was accepted";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("'bogus'"), std::string::npos) << e.what();
  }
  auto counted = Parse({"prog", "a", "b", "c"});
  EXPECT_THROW(counted.Positional(1, 2, "one or two files"), UsageError);
  EXPECT_EQ(counted.Positional(1, 3, "up to three files").size(), 3u);
  EXPECT_THROW(Parse({"prog", "-x"}), UsageError) << "single-dash options are not ours";
  EXPECT_NO_THROW(Parse({"prog", "-"}).Positional(1, 1, "a file or -"));
}

TEST(CommandLine, RejectsBadInput) {
  EXPECT_THROW(Parse({"prog", "--count"}), UsageError);
  EXPECT_THROW(Parse({"prog", "--verbose=1"}), UsageError);
  auto bad_number = Parse({"prog", "--count", "5x", "--rate", "nan"});
  EXPECT_THROW(bad_number.Int("count", 0), UsageError);
  EXPECT_THROW(bad_number.Double("rate", 0), UsageError);
  auto unknown = Parse({"prog", "--cuont", "5"});
  unknown.Int("count", 0);
  EXPECT_THROW(unknown.Finish(), UsageError);
}

}  // namespace
}  // namespace frontel
