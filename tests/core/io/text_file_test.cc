#include "core/io/text_file.h"

#include <filesystem>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/io/temp_file.h"
#include "tests/testing/command_line.h"
#include "tests/testing/eigen_matchers.h"

namespace mocap::io {
namespace {

using ::mocap::testing::IsOk;
using ::mocap::testing::ReadWholeFile;
using ::mocap::testing::StatusIs;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

TEST(TextFile, HandsOutLinesWithoutTerminatorsAndCountsThem) {
  TextFile file = TextFile::FromString("mixed.txt", "one\r\ntwo\n\nlast");
  absl::string_view line;
  std::vector<std::string> lines;
  while (file.NextLine(&line)) lines.push_back(std::string(line));
  EXPECT_THAT(lines, ElementsAre("one", "two", "", "last"));
  EXPECT_EQ(file.line_number(), 4);
  EXPECT_EQ(file.Error("bad").message(), "mixed.txt:4: bad");
  EXPECT_EQ(file.ErrorAt(2, "worse").code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(file.FileError("empty").message(), "mixed.txt: empty");
}

TEST(TextFile, UnreadLineReturnsTheSameLineAgain) {
  TextFile file = TextFile::FromString("two.txt", "a\nb\n");
  absl::string_view line;
  ASSERT_TRUE(file.NextLine(&line));
  ASSERT_TRUE(file.NextLine(&line));
  file.UnreadLine();
  file.UnreadLine();  // only one step back
  EXPECT_EQ(file.line_number(), 1);
  ASSERT_TRUE(file.NextLine(&line));
  EXPECT_EQ(line, "b");
  EXPECT_EQ(file.line_number(), 2);
  EXPECT_FALSE(file.NextLine(&line));
}

TEST(TextFile, ReadsFilesAndReportsMissingOnes) {
  absl::StatusOr<TextFile> file = TextFile::Read(WriteTempFile("read.txt", " \t\n"));
  ASSERT_THAT(file, IsOk());
  EXPECT_TRUE(file->IsBlank());
  EXPECT_THAT(TextFile::Read(TempPath("not_there.txt")),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("not_there.txt")));
  ASSERT_THAT(WriteTextFile(TempPath("written.txt"), "x\ny"), IsOk());
  absl::StatusOr<TextFile> written = TextFile::Read(TempPath("written.txt"));
  ASSERT_THAT(written, IsOk());
  EXPECT_FALSE(written->IsBlank());
  EXPECT_THAT(WriteTextFile(TempPath("missing_dir/x.txt"), "x"),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("missing_dir/x.txt")));
}

TEST(TextFileWriter, NothingStandsUnderTheNameUntilCommit) {
  const std::string path = WriteTempFile("replaced.txt", "old");
  {
    absl::StatusOr<TextFileWriter> writer = TextFileWriter::Open(path);
    ASSERT_THAT(writer, IsOk());
    ASSERT_THAT(writer->Append("new "), IsOk());
    ASSERT_THAT(writer->Append("text"), IsOk());
    EXPECT_EQ(ReadWholeFile(path), "old");  // the old file until Commit
    ASSERT_THAT(writer->Commit(), IsOk());
  }
  EXPECT_EQ(ReadWholeFile(path), "new text");
  {
    absl::StatusOr<TextFileWriter> abandoned = TextFileWriter::Open(path);
    ASSERT_THAT(abandoned, IsOk());
    ASSERT_THAT(abandoned->Append("half"), IsOk());
  }  // destroyed without Commit: the file as it was, no temporary left
  EXPECT_EQ(ReadWholeFile(path), "new text");
  int entries = 0;
  for (const auto& entry : std::filesystem::directory_iterator(TempFolder())) {
    entries += entry.path().filename().string().rfind("replaced.txt", 0) == 0;
  }
  EXPECT_EQ(entries, 1);
  EXPECT_THAT(TextFileWriter::Open(TempPath("missing_dir/x.txt")).status(),
              StatusIs(absl::StatusCode::kNotFound, HasSubstr("missing_dir/x.txt")));
  // A second Commit fails instead of renaming twice.
  absl::StatusOr<TextFileWriter> once = TextFileWriter::Open(TempPath("once.txt"));
  ASSERT_THAT(once, IsOk());
  ASSERT_THAT(once->Commit(), IsOk());
  EXPECT_FALSE(once->Commit().ok());
  EXPECT_FALSE(once->Append("late").ok());
}

TEST(ParseFiniteDouble, AcceptsNumbersOnly) {
  double value = 0.0;
  EXPECT_TRUE(ParseFiniteDouble("-1.5e-3", &value));
  EXPECT_EQ(value, -1.5e-3);
  EXPECT_TRUE(ParseFiniteDouble(".0083333", &value));
  EXPECT_EQ(value, 0.0083333);
  for (const char* bad : {"", "nan", "NaN", "inf", "-inf", "1.0x", "1,5", "1e400"}) {
    EXPECT_FALSE(ParseFiniteDouble(bad, &value)) << bad;
  }
  EXPECT_EQ(value, 0.0083333);  // untouched by failures
  int number = 0;
  EXPECT_TRUE(ParseInt("343", &number));
  EXPECT_EQ(number, 343);
  EXPECT_FALSE(ParseInt("3.5", &number));
}

TEST(SplitWhitespace, DropsEmptyTokens) {
  EXPECT_THAT(SplitWhitespace("  root\t1 2  3 "), ElementsAre("root", "1", "2", "3"));
  EXPECT_THAT(SplitWhitespace(""), ElementsAre());
  EXPECT_THAT(SplitFields("a,,b", ','), ElementsAre("a", "", "b"));
}

TEST(FileStem, DropsDirectoriesAndTheLastExtension) {
  EXPECT_EQ(FileStem("a/b/02_01.amc"), "02_01");
  EXPECT_EQ(FileStem("walk.tar.gz"), "walk.tar");
  EXPECT_EQ(FileStem("plain"), "plain");
  EXPECT_EQ(FileStem("dir/.hidden"), ".hidden");
}

}  // namespace
}  // namespace mocap::io
