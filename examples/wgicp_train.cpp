/*
 * wgicp_train — train the weight network end to end through the differentiable
 * registration.
 *
 *   wgicp_train -data ../shared/data -out models/wgicp_default.wgnn -log train.csv
 *
 * Training pairs (t, t + s), s in {1, 2, 3}, come from the real scans of
 * <data>/kitti_raw_0005_even (frames [0, 44) with their reference poses) and from
 * simulated drives with exact poses (seeds 101-104 on KITTI trajectory 00); validation
 * uses real frames [44, 55) and a simulated drive with seed 201 on trajectory 02. Real
 * frames [55, 77) and the drives with seeds 301-303 are never seen: wgicp_evaluate
 * reports on them (docs/RESULTS.md). Without the data folder the training uses
 * simulated drives on the built-in path only.
 *
 * The whole training state goes to <out>.checkpoint after every epoch; a run that was
 * killed continues with -resume and ends with the model an uninterrupted run gives.
 */
#include "cli_args.h"

#include <pcl_wgicp/common/atomic_file.h>
#include <pcl_wgicp/core/model_io.h>
#include <pcl_wgicp/core/point_features.h>
#include <pcl_wgicp/core/weight_network.h>
#include <pcl_wgicp/train/dataset.h>
#include <pcl_wgicp/train/trainer.h>

#include <pcl/console/parse.h>

#include <omp.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

namespace
{

void
printHelp(const char* program)
{
  std::printf(
      "Usage: %s -out <model.wgnn> [options]\n"
      "Trains the per-point weight network through the differentiable registration.\n"
      "  -out <file>           model file to write (the best validation epoch)\n"
      "  -log <file.csv>       per-epoch log (default: <out>.csv)\n"
      "  -data <folder>        data folder (default $PCL_WGICP_DATA_DIR, else "
      "../shared/data);\n"
      "                        absent, or -data none: simulated drives on the\n"
      "                        built-in path only; a given folder must exist\n"
      "  -no_real              do not use the real scans\n"
      "  -sim_train <n>        simulated training drives, at most 4 (default 4)\n"
      "  -sim_traffic <n>      more simulated training drives in dense traffic (8 "
      "vehicles moving\n"
      "                        alongside), at most 4 (default 2); with n > 0 a "
      "traffic drive joins\n"
      "                        the validation\n"
      "  -deskew <on|off>      deskew the real scans (default on; simulated scans "
      "are instantaneous)\n"
      "  -sim_frames <n>       frames per simulated drive (default: the splits', 40 "
      "and 30)\n"
      "  -azimuth_step <deg>   simulated lidar resolution (default 0.17)\n"
      "  -voxel <m>            voxel size (default 0.5)\n"
      "  -epochs <n>           at most this many epochs (default 60)\n"
      "  -pairs <n>            pairs per epoch (default 400; 0 = all)\n"
      "  -batch <n>            pairs per Adam step (default 8)\n"
      "  -lr <a>               Adam learning rate (default 3e-3)\n"
      "  -patience <n>         early stopping patience in epochs (default 8)\n"
      "  -decay <n>            halve the learning rate after n epochs without progress "
      "(default 3)\n"
      "  -minutes <m>          wall-time budget (default 45)\n"
      "  -kd <k>               soft correspondences (default 3)\n"
      "  -ratios <r1,r2,..>    hard rejection ratios drawn per pair, on top of the "
      "soft\n"
      "                        rejection (default 0: the soft rejection only; "
      "validation\n"
      "                        averages them)\n"
      "  -real_repeat <n>      draw the real training pairs n times as often (default "
      "1)\n"
      "  -features <cells|nearest>  the shape features' neighbourhood: 1 m cell "
      "blocks\n"
      "                        (default: no k-NN search for the weights at inference) "
      "or\n"
      "                        the k = 20 nearest neighbours\n"
      "  -tau <m>              soft-correspondence scale (default 0.5)\n"
      "  -max_corr <m>         maximum correspondence distance (default 1.5)\n"
      "  -seed <s>             pair order and augmentation seed (default 1)\n"
      "  -init_seed <s>        network initialisation seed (default 1)\n"
      "  -no_augment           no rotation, dropout or range noise\n"
      "  -threads <n>          threads (default: all cores; the model does not depend "
      "on it)\n"
      "  -checkpoint <file>    training state after every epoch (default: "
      "<out>.checkpoint;\n"
      "                        none: no checkpoints); removed once the model is "
      "written\n"
      "  -resume               continue from the checkpoint (same options and data): "
      "the\n"
      "                        model equals that of an uninterrupted run\n"
      "  -h                    this help\n",
      program);
}

[[noreturn]] void
failWith(const std::string& message)
{
  std::fflush(stdout);
  std::fprintf(stderr, "wgicp_train: %s\n", message.c_str());
  std::exit(1);
}

} // namespace

int
main(int argc, char** argv)
{
  if (pcl::console::find_switch(argc, argv, "-h")
      || pcl::console::find_switch(argc, argv, "--help")) {
    printHelp(argv[0]);
    return 0;
  }
  try {
    std::string out, log;
    std::string data = pcl_wgicp::train::defaultDataDirectory();
    int real_repeat = 1;
    int sim_train = 4, sim_frames = 0, init_seed = 1, threads = 0, seed = 1;
    double voxel = 0.5, minutes = 45.0;
    pcl_wgicp::LidarSimulatorParameters sim;
    pcl_wgicp::train::TrainerOptions options;
    options.epochs = 60;
    options.pairs_per_epoch = 400;
    options.learning_rate = 3e-3;
    options.patience = 8;
    options.decay_patience = 3;
    options.batch_size = 8;
    cli::parseArgument(argc, argv, "-out", out);
    cli::parseArgument(argc, argv, "-log", log);
    const bool data_given = cli::parseArgument(argc, argv, "-data", data) >= 0;
    cli::parseArgument(argc, argv, "-sim_train", sim_train);
    int sim_traffic = 2;
    cli::parseArgument(argc, argv, "-sim_traffic", sim_traffic);
    std::string deskew = "on";
    cli::parseArgument(argc, argv, "-deskew", deskew);
    cli::parseArgument(argc, argv, "-real_repeat", real_repeat);
    cli::parseArgument(argc, argv, "-sim_frames", sim_frames);
    cli::parseArgument(argc, argv, "-azimuth_step", sim.lidar.azimuth_step_deg);
    cli::parseArgument(argc, argv, "-voxel", voxel);
    cli::parseArgument(argc, argv, "-epochs", options.epochs);
    cli::parseArgument(argc, argv, "-pairs", options.pairs_per_epoch);
    cli::parseArgument(argc, argv, "-batch", options.batch_size);
    cli::parseArgument(argc, argv, "-lr", options.learning_rate);
    cli::parseArgument(argc, argv, "-patience", options.patience);
    cli::parseArgument(argc, argv, "-decay", options.decay_patience);
    cli::parseArgument(argc, argv, "-minutes", minutes);
    cli::parseArgument(argc, argv, "-kd", options.soft_correspondences);
    options.rejection_ratios = { 0.0 };
    std::vector<double> ratios;
    if (pcl::console::parse_x_arguments(argc, argv, "-ratios", ratios) > 0)
      options.rejection_ratios = ratios;
    std::string features = "cells";
    cli::parseArgument(argc, argv, "-features", features);
    if (features == "nearest")
      options.feature_neighbourhood = pcl_wgicp::core::FeatureNeighbourhood::nearest;
    else if (features != "cells")
      failWith("-features must be cells or nearest, not '" + features + "'");
    cli::parseArgument(argc, argv, "-tau", options.soft_scale);
    cli::parseArgument(argc, argv, "-max_corr", options.max_correspondence_distance);
    cli::parseArgument(argc, argv, "-seed", seed);
    cli::parseArgument(argc, argv, "-init_seed", init_seed);
    cli::parseArgument(argc, argv, "-threads", threads);
    std::string checkpoint;
    cli::parseArgument(argc, argv, "-checkpoint", checkpoint);
    const bool resume = pcl::console::find_switch(argc, argv, "-resume");
    options.augment = !pcl::console::find_switch(argc, argv, "-no_augment");
    const bool use_real = !pcl::console::find_switch(argc, argv, "-no_real");
    if (out.empty())
      failWith("-out <model.wgnn> is required (-h for help)");
    if (log.empty())
      log = out + ".csv";
    if (checkpoint.empty())
      checkpoint = out + ".checkpoint";
    if (checkpoint == "none")
      checkpoint.clear();
    if (resume && checkpoint.empty())
      failWith("-resume needs a checkpoint (not -checkpoint none)");
    if (real_repeat < 1 || real_repeat > 10)
      failWith("-real_repeat must be between 1 and 10");
    if (sim_train < 0 || sim_train > 4)
      failWith("-sim_train must be between 0 and 4");
    if (sim_traffic < 0 || sim_traffic > 4)
      failWith("-sim_traffic must be between 0 and 4");
    if (deskew != "on" && deskew != "off")
      failWith("-deskew must be on or off");
    if (sim_frames < 0 || sim_frames == 1)
      failWith("-sim_frames must be at least 2");
    if (!(voxel >= 0.05 && voxel <= 5.0))
      failWith("-voxel must be between 0.05 and 5 m");
    if (options.epochs < 0 || options.pairs_per_epoch < 0 || options.batch_size < 1
        || options.patience < 1 || options.decay_patience < 0)
      failWith("-epochs, -pairs and -decay must not be negative, -batch and -patience "
               "at least 1");
    if (!(options.learning_rate > 0.0 && options.learning_rate < 1.0))
      failWith("-lr must be in (0, 1)");
    if (options.soft_correspondences < 1 || options.soft_correspondences > 10)
      failWith("-kd must be between 1 and 10");
    if (!(options.soft_scale > 0.0) || !(options.max_correspondence_distance > 0.0))
      failWith("-tau and -max_corr must be positive");
    for (const double r : options.rejection_ratios)
      if (!(r >= 0.0 && r < 1.0))
        failWith("-ratios must be in [0, 1)");
    if (!(minutes > 0.0))
      failWith("-minutes must be positive");
    if (!(sim.lidar.azimuth_step_deg >= 0.05 && sim.lidar.azimuth_step_deg <= 10.0))
      failWith("-azimuth_step must be between 0.05 and 10 degrees");
    if (threads < 0)
      failWith("-threads must not be negative");
    if (seed < 0 || init_seed < 0)
      failWith("-seed and -init_seed must not be negative");
    options.threads = threads;
    options.max_minutes = minutes;
    options.seed = static_cast<std::uint32_t>(seed);
    options.checkpoint_path = checkpoint;
    options.resume = resume;
    if (threads > 0)
      omp_set_num_threads(threads);
    std::string csv // the log, rewritten whole after every epoch
        = "epoch,train_loss,train_pairs,skipped_not_converged,skipped_no_gradient,"
          "skipped_failed,val_loss,val_rpe_t_cm,val_rpe_r_deg,val_pairs,val_failed,"
          "best,"
          "learning_rate,seconds\n";
    const auto writeLog = [&log, &csv] {
      pcl_wgicp::common::writeStreamAtomically(log,
                                               [&csv](std::ostream& f) { f << csv; });
    };
    try {
      writeLog();
    } catch (const std::exception&) {
      failWith("cannot write the log " + log);
    }
    if (resume)
      std::printf(std::filesystem::exists(checkpoint)
                      ? "resuming from %s\n"
                      : "no checkpoint %s yet: training from the start\n",
                  checkpoint.c_str());

    // --- data ---
    const auto t0 = std::chrono::steady_clock::now();
    const auto seconds = [&t0] {
      return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
          .count();
    };
    const pcl_wgicp::train::DataSplits splits;
    const bool have_data = pcl_wgicp::train::isDataDirectory(data);
    if (data_given && data == "none")
      data.clear();
    else if (data_given && !have_data) // only the default may be absent
      failWith("-data " + data + ": not a data folder (no README.md in it)");
    if (!have_data)
      std::printf("no data folder (%s): simulated drives on the built-in path only\n",
                  data.empty() ? "-data none" : data.c_str());
    pcl_wgicp::train::Trainer trainer(options);
    std::ostringstream provenance;
    std::vector<std::string> validation_names;
    const std::string real = data + "/kitti_raw_0005_even";
    auto loadReal = [&](std::size_t first, std::size_t last) {
      const std::string poses = real + "/poses_reference.txt";
      return deskew == "on"
                 ? pcl_wgicp::train::loadRealSequenceDeskewed(
                     real, poses, first, last, voxel, splits.real_frame_period, threads)
                 : pcl_wgicp::train::loadRealSequence(real, poses, first, last, voxel);
    };
    if (have_data && use_real) {
      std::printf("loading real scans %s%s ...\n",
                  real.c_str(),
                  deskew == "on" ? " (deskewed)" : "");
      auto train_seq = std::make_shared<pcl_wgicp::train::Sequence>(
          loadReal(splits.real_train_first, splits.real_train_last));
      auto val_seq = std::make_shared<pcl_wgicp::train::Sequence>(
          loadReal(splits.real_validation_first, splits.real_validation_last));
      std::printf("  train %s (%zu frames, %zu points in the first), validation %s\n",
                  train_seq->name.c_str(),
                  train_seq->clouds.size(),
                  train_seq->clouds[0]->size(),
                  val_seq->name.c_str());
      provenance << "real kitti_raw_0005_even train " << train_seq->name << " (x"
                 << real_repeat << ") val " << val_seq->name << "; ";
      for (int r = 0; r < real_repeat;
           ++r) // oversampled: one real drive against four simulated
        trainer.addTrainingSequence(train_seq);
      trainer.addValidationSequence(val_seq);
      validation_names.push_back(val_seq->name);
    }
    const std::string data_for_sim = have_data ? data : std::string();
    pcl_wgicp::LidarSimulatorParameters traffic = sim;
    traffic.scene.traffic_vehicles = pcl_wgicp::train::DataSplits::kTrafficVehicles;
    // One simulated drive for training or validation, in traffic or not.
    auto addSimulated = [&](pcl_wgicp::train::SimulatedDrive drive,
                            bool in_traffic,
                            bool training) {
      if (sim_frames > 0)
        drive.frames = static_cast<std::size_t>(sim_frames);
      auto seq = std::make_shared<pcl_wgicp::train::Sequence>(
          pcl_wgicp::train::simulateDrive(
              drive, data_for_sim, in_traffic ? traffic : sim, voxel));
      if (in_traffic)
        seq->name += " traffic";
      if (training) {
        std::printf("  simulated train %s (%zu points in the first frame), %.0f s\n",
                    seq->name.c_str(),
                    seq->clouds[0]->size(),
                    seconds());
        provenance << "train " << seq->name << "; ";
        trainer.addTrainingSequence(seq);
      } else {
        std::printf("  simulated validation %s\n", seq->name.c_str());
        provenance << "val " << seq->name << "; ";
        trainer.addValidationSequence(seq);
        validation_names.push_back(seq->name);
      }
    };
    for (int i = 0; i < sim_train; ++i)
      addSimulated(splits.sim_train[static_cast<std::size_t>(i)], false, true);
    for (int i = 0; i < sim_traffic; ++i)
      addSimulated(splits.sim_train_traffic[static_cast<std::size_t>(i)], true, true);
    if (sim_traffic > 0)
      for (const pcl_wgicp::train::SimulatedDrive& drive :
           splits.sim_validation_traffic)
        addSimulated(drive, true, false);
    for (const pcl_wgicp::train::SimulatedDrive& drive : splits.sim_validation)
      addSimulated(drive, false, false);
    if (trainer.numTrainingPairs() == 0)
      failWith("no training pairs (use the real scans or -sim_train >= 1)");
    std::printf("%zu training pairs; data ready in %.0f s\n",
                trainer.numTrainingPairs(),
                seconds());

    // --- network ---
    pcl_wgicp::core::WeightNetwork<float> network;
    network.initialize(static_cast<std::uint32_t>(init_seed));
    Eigen::VectorXf mean, stddev;
    trainer.inputStatistics(mean, stddev);
    network.setInputStandardization(mean, stddev);
    network.setNumberOfThreads(threads);

    // --- training ---
    const auto on_epoch = [&](const pcl_wgicp::train::EpochRecord& r) {
      std::fprintf(stderr, "\r%80s\r", "");
      std::printf(
          "epoch %2d  train loss %.5f (%d pairs; skipped %d not converged, %d no "
          "gradient, "
          "%d failed)  val loss %.5f  RPE %.2f cm %.3f deg (%d/%d failed)%s  %.0f "
          "s%s\n",
          r.epoch,
          r.train_loss,
          r.train_pairs,
          r.skipped_not_converged,
          r.skipped_no_gradient,
          r.skipped_failed,
          r.validation.loss,
          100.0 * r.validation.translation_error,
          r.validation.rotation_error,
          r.validation.failed,
          r.validation.pairs,
          r.best ? "  *best*" : "",
          r.seconds,
          r.restored ? "  (from the checkpoint)" : "");
      for (std::size_t k = 0; k < r.validation.sequence_translation_error.size(); ++k)
        std::printf("    %s: %.3f cm\n",
                    validation_names[k].c_str(),
                    100.0 * r.validation.sequence_translation_error[k]);
      std::fflush(stdout);
      char line[512];
      std::snprintf(line,
                    sizeof line,
                    "%d,%.7f,%d,%d,%d,%d,%.7f,%.5f,%.6f,%d,%d,%d,%.3g,%.1f\n",
                    r.epoch,
                    r.train_loss,
                    r.train_pairs,
                    r.skipped_not_converged,
                    r.skipped_no_gradient,
                    r.skipped_failed,
                    r.validation.loss,
                    100.0 * r.validation.translation_error,
                    r.validation.rotation_error,
                    r.validation.pairs,
                    r.validation.failed,
                    r.best ? 1 : 0,
                    r.learning_rate,
                    r.seconds);
      csv += line;
      writeLog();
    };
    const auto on_pair = [&](int done, int total, double loss) {
      if (done % 5 == 0 || done == total)
        std::fprintf(stderr,
                     "\r  pair %d/%d  running loss %.5f  %.0f s   ",
                     done,
                     total,
                     loss,
                     seconds());
    };
    const pcl_wgicp::train::ValidationResult plain = trainer.validate(nullptr);
    std::printf(
        "plain GICP (all weights 1) on validation: loss %.5f  RPE %.2f cm %.3f deg "
        "(%d/%d failed)\n",
        plain.loss,
        100.0 * plain.translation_error,
        plain.rotation_error,
        plain.failed,
        plain.pairs);
    for (std::size_t k = 0; k < plain.sequence_translation_error.size(); ++k)
      std::printf("    %s: %.3f cm\n",
                  validation_names[k].c_str(),
                  100.0 * plain.sequence_translation_error[k]);
    const auto history = trainer.train(network, on_epoch, on_pair);

    // --- model ---
    const auto& last = history.back();
    std::ostringstream description;
    description << "pcl_wgicp weight network trained by wgicp_train: "
                << provenance.str() << "voxel " << voxel << " m, k_d "
                << options.soft_correspondences << ", tau " << options.soft_scale
                << " m, max_corr " << options.max_correspondence_distance << " m, lr "
                << options.learning_rate << ", batch " << options.batch_size
                << ", rejection ratios";
    for (const double r : options.rejection_ratios)
      description << " " << r;
    description << ", seed " << seed << ", init_seed " << init_seed << ", "
                << history.size() - 1 << " epochs, " << static_cast<int>(last.seconds)
                << " s";
    const pcl_wgicp::core::Model model = pcl_wgicp::core::makeModel(
        network,
        pcl_wgicp::core::pointFeatureNames(false, options.feature_neighbourhood),
        description.str());
    pcl_wgicp::core::saveModel(model, out);
    if (!checkpoint.empty())
      std::filesystem::remove(checkpoint);
    std::printf("wrote %s (best validation epoch), log %s, %.0f s in all\n",
                out.c_str(),
                log.c_str(),
                seconds());
    return 0;
  } catch (const std::exception& e) {
    failWith(e.what());
  }
}
