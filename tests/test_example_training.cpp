// End-to-end runs of examples/wgicp_train and examples/wgicp_evaluate on tiny simulated
// data (no data folder needed): clear one-line errors, a model that loads, the results
// files.
#include "example_runner.h"

#include <pcl_wgicp/core/model_io.h>
#include <pcl_wgicp/train/checkpoint.h>

#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

// This file's own namespace: the unity build compiles several test files together.
namespace test_example_training
{

using pcl_wgicp_test::isOneLine;
using pcl_wgicp_test::lastLine;
using pcl_wgicp_test::ProgramRun;
using pcl_wgicp_test::readLines;
using pcl_wgicp_test::runExample;
using pcl_wgicp_test::TempDir;

TEST(ExampleTraining, TrainHelpAndBadInput)
{
  PCL_WGICP_REQUIRE_EXAMPLE("wgicp_train");
  const ProgramRun help = runExample("wgicp_train", { "-h" });
  EXPECT_EQ(help.status, 0);
  EXPECT_NE(help.output.find("-ratios"), std::string::npos);
  const ProgramRun no_out = runExample("wgicp_train", {});
  EXPECT_EQ(no_out.status, 1);
  EXPECT_TRUE(isOneLine(no_out.output)) << no_out.output;
  EXPECT_EQ(lastLine(no_out.output),
            "wgicp_train: -out <model.wgnn> is required (-h for help)");
  TempDir dir;
  for (const auto& bad : std::vector<std::vector<std::string>>{ { "-lr", "-1" },
                                                                { "-ratios", "0,1.5" },
                                                                { "-voxel", "0" },
                                                                { "-sim_train", "9" },
                                                                { "-sim_traffic", "5" },
                                                                { "-deskew", "maybe" },
                                                                { "-batch", "0" } }) {
    std::vector<std::string> args = { "-out", dir / "m.wgnn" };
    args.insert(args.end(), bad.begin(), bad.end());
    const ProgramRun run = runExample("wgicp_train", args);
    EXPECT_EQ(run.status, 1) << bad[0];
    EXPECT_TRUE(isOneLine(run.output)) << run.output;
    EXPECT_EQ(run.output.rfind("wgicp_train: ", 0), 0u) << run.output;
    EXPECT_NE(run.output.find(bad[0]), std::string::npos) << run.output;
  }
  const ProgramRun unwritable
      = runExample("wgicp_train", { "-out", dir / "no/such/dir/m.wgnn" });
  EXPECT_EQ(unwritable.status, 1);
  EXPECT_NE(lastLine(unwritable.output).find("cannot write the log"),
            std::string::npos);
}

TEST(ExampleTraining, TinyTrainThenEvaluate)
{
  PCL_WGICP_REQUIRE_EXAMPLE("wgicp_train");
  PCL_WGICP_REQUIRE_EXAMPLE("wgicp_evaluate");
  TempDir dir;
  const std::string model = dir / "tiny.wgnn";
  const ProgramRun train = runExample("wgicp_train",
                                      { "-out",
                                        model,
                                        "-data",
                                        "none",
                                        "-sim_train",
                                        "1",
                                        "-sim_traffic",
                                        "1",
                                        "-sim_frames",
                                        "4",
                                        "-azimuth_step",
                                        "2",
                                        "-epochs",
                                        "1",
                                        "-pairs",
                                        "3",
                                        "-threads",
                                        "2" });
  ASSERT_EQ(train.status, 0) << train.output;
  EXPECT_NE(train.output.find("no data folder"), std::string::npos);
  EXPECT_NE(train.output.find("simulated validation"), std::string::npos);
  EXPECT_NE(train.output.find(" traffic"), std::string::npos) << train.output;
  EXPECT_NE(train.output.find("plain GICP (all weights 1) on validation"),
            std::string::npos);
  pcl_wgicp::core::Model m;
  ASSERT_NO_THROW(m = pcl_wgicp::core::loadModel(model));
  EXPECT_NE(m.description.find("wgicp_train"), std::string::npos);
  const auto log = readLines(model + ".csv");
  ASSERT_EQ(log.size(), 3u) << "header, epoch 0 (untrained), epoch 1";
  EXPECT_EQ(log[0].rfind("epoch,train_loss,", 0), 0u);
  EXPECT_EQ(log[2].rfind("1,", 0), 0u);

  const ProgramRun no_out = runExample("wgicp_evaluate", { "-model", model });
  EXPECT_EQ(no_out.status, 1);
  EXPECT_TRUE(isOneLine(no_out.output)) << no_out.output;
  const ProgramRun no_model = runExample(
      "wgicp_evaluate", { "-out", dir / "r", "-model", dir / "missing.wgnn" });
  EXPECT_EQ(no_model.status, 1);
  EXPECT_NE(lastLine(no_model.output).find("missing.wgnn"), std::string::npos)
      << no_model.output;

  const ProgramRun eval = runExample("wgicp_evaluate",
                                     { "-out",
                                       dir / "r",
                                       "-model",
                                       model,
                                       "-data",
                                       "none",
                                       "-sim_frames",
                                       "3",
                                       "-seeds",
                                       "1",
                                       "-threads",
                                       "2" });
  ASSERT_EQ(eval.status, 0) << eval.output;
  // 2 plain + pcl::GICP + plain with the motion prior + 4 learned + 3 learned_rank +
  // 3 random + 3 planarity + 1 adaptive rows, and a header.
  EXPECT_EQ(readLines(dir / "r/summary.csv").size(), 19u);
  std::stringstream md;
  md << std::ifstream(dir / "r/summary.md").rdbuf();
  EXPECT_NE(md.str().find("Targets on simulated"), std::string::npos);
  EXPECT_NE(md.str().find("| learned 50% |"), std::string::npos);
  EXPECT_NE(md.str().find("| learned 25% − random 25% (seed mean) |"),
            std::string::npos);
  EXPECT_NE(md.str().find("| pcl::GICP − plain (k_d 3) |"), std::string::npos);
  std::stringstream svg;
  svg << std::ifstream(dir / "r/error_vs_rejection.svg").rdbuf();
  // An SVG document: Cairo writes the XML declaration, then the <svg> element.
  EXPECT_EQ(svg.str().rfind("<?xml", 0), 0u);
  EXPECT_NE(svg.str().find("<svg"), std::string::npos);
  EXPECT_NE(svg.str().find("</svg>"), std::string::npos);
  // 3 drives x 2 pairs x 18 methods, and a header.
  EXPECT_EQ(readLines(dir / "r/per_frame.csv").size(), 109u);
}

// wgicp_train killed with SIGKILL in the middle of its third epoch, then run again
// with -resume, writes the model of an uninterrupted run.
TEST(ExampleTraining, KilledTrainingResumesToTheSameModel)
{
  PCL_WGICP_REQUIRE_EXAMPLE("wgicp_train");
  TempDir dir;
  const auto args = [&dir](const std::string& out) {
    return std::vector<std::string>{ "-out",        dir / out, "-data",         "none",
                                     "-sim_train",  "1",       "-sim_traffic",  "0",
                                     "-sim_frames", "5",       "-azimuth_step", "2",
                                     "-epochs",     "5",       "-pairs",        "4",
                                     "-patience",   "10",      "-threads",      "2" };
  };
  const ProgramRun whole = runExample("wgicp_train", args("whole.wgnn"));
  ASSERT_EQ(whole.status, 0) << whole.output;
  EXPECT_FALSE(std::filesystem::exists(dir / "whole.wgnn.checkpoint"))
      << "removed once the model is written";

  // The same run, killed once its checkpoint holds epoch 2.
  const std::string checkpoint = dir / "killed.wgnn.checkpoint";
  std::vector<std::string> argv_strings = args("killed.wgnn");
  argv_strings.insert(argv_strings.begin(),
                      (pcl_wgicp_test::examplesDir() / "wgicp_train").string());
  std::vector<char*> argv;
  for (std::string& a : argv_strings)
    argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    const int null = ::open("/dev/null", O_WRONLY);
    ::dup2(null, 1);
    ::dup2(null, 2);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  std::size_t epochs_saved = 0;
  for (int i = 0; i < 12000 && epochs_saved < 3; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    try {
      epochs_saved = pcl_wgicp::train::loadCheckpoint(checkpoint).history.size();
    } catch (const pcl_wgicp::train::CheckpointError&) {
      // not written yet; a whole file or none, never half of one
    }
  }
  ::kill(child, SIGKILL);
  int status = 0;
  ::waitpid(child, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the run ended before it could be killed";
  ASSERT_GE(epochs_saved, 3u);
  EXPECT_FALSE(std::filesystem::exists(dir / "killed.wgnn"));
  // The log is rewritten after the checkpoint of each epoch: a kill between the two
  // leaves the last checkpointed epoch out of it (the resumed run writes it).
  const auto log = readLines(dir / "killed.wgnn.csv");
  EXPECT_GE(log.size(), epochs_saved)
      << "header and every checkpointed epoch but perhaps the last, every line whole";

  std::vector<std::string> resume = args("killed.wgnn");
  resume.push_back("-resume");
  const ProgramRun resumed = runExample("wgicp_train", resume);
  ASSERT_EQ(resumed.status, 0) << resumed.output;
  EXPECT_NE(resumed.output.find("resuming from"), std::string::npos) << resumed.output;
  EXPECT_NE(resumed.output.find("(from the checkpoint)"), std::string::npos);
  const pcl_wgicp::core::Model a = pcl_wgicp::core::loadModel(dir / "whole.wgnn");
  const pcl_wgicp::core::Model b = pcl_wgicp::core::loadModel(dir / "killed.wgnn");
  EXPECT_TRUE(a.parameters == b.parameters)
      << "max difference " << (a.parameters - b.parameters).cwiseAbs().maxCoeff();
  EXPECT_EQ(readLines(dir / "killed.wgnn.csv").size(),
            readLines(dir / "whole.wgnn.csv").size());
}

} // namespace test_example_training
