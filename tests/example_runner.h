// Running the example programs from tests: they are found next to the test in the build
// tree
// (../examples/), or in $PCL_WGICP_EXAMPLES_DIR; tests skip when a program is absent.
#pragma once

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace pcl_wgicp_test
{

/** The folder holding the example programs. */
inline std::filesystem::path
examplesDir()
{
  if (const char* env = std::getenv("PCL_WGICP_EXAMPLES_DIR"))
    return env;
  std::error_code ec;
  const std::filesystem::path self
      = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::filesystem::path() : self.parent_path().parent_path() / "examples";
}

/** Skip the test (with the path) when the example program was not built. */
#define PCL_WGICP_REQUIRE_EXAMPLE(name)                                                \
  do {                                                                                 \
    if (!std::filesystem::exists(pcl_wgicp_test::examplesDir() / (name)))              \
      GTEST_SKIP() << "example program not built: "                                    \
                   << (pcl_wgicp_test::examplesDir() / (name))                         \
                   << " (build the examples or set PCL_WGICP_EXAMPLES_DIR)";           \
  } while (0)

struct ProgramRun {
  int status = -1;
  std::string output; // stdout and stderr together
};

/** Run an example program with arguments (shell-quoted), capturing its output. */
inline ProgramRun
runExample(const std::string& name, const std::vector<std::string>& args)
{
  std::string command = "'" + (examplesDir() / name).string() + "'";
  for (const std::string& a : args)
    command += " '" + a + "'";
  command += " 2>&1";
  ProgramRun run;
  FILE* pipe = ::popen(command.c_str(), "r");
  if (!pipe)
    return run;
  std::array<char, 4096> buffer;
  std::size_t n = 0;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0)
    run.output.append(buffer.data(), n);
  const int status = ::pclose(pipe);
  run.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return run;
}

/** A fresh temporary folder per test, removed afterwards. */
class TempDir
{
public:
  explicit TempDir(const std::string& prefix = "pcl_wgicp_ex_")
  {
    const auto* info = testing::UnitTest::GetInstance()->current_test_info();
    path_ = std::filesystem::temp_directory_path()
            / (prefix + std::string(info->name()) + "_" + std::to_string(::getpid()));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir()
  {
    std::filesystem::remove_all(path_);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::string operator/(const std::string& name) const
  {
    return (path_ / name).string();
  }
  const std::filesystem::path& path() const
  {
    return path_;
  }

private:
  std::filesystem::path path_;
};

/** The lines of a text file. */
inline std::vector<std::string>
readLines(const std::string& path)
{
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);)
    lines.push_back(line);
  return lines;
}

/** The last line of the output: errors must be one readable line. */
inline std::string
lastLine(const std::string& output)
{
  std::string s = output;
  while (!s.empty() && s.back() == '\n')
    s.pop_back();
  return s.substr(s.find_last_of('\n') == std::string::npos ? 0
                                                            : s.find_last_of('\n') + 1);
}

/** Whether the output is exactly one line (an optional trailing newline allowed). */
inline bool
isOneLine(const std::string& output)
{
  std::string s = output;
  while (!s.empty() && s.back() == '\n')
    s.pop_back();
  return !s.empty() && s.find('\n') == std::string::npos;
}

} // namespace pcl_wgicp_test
