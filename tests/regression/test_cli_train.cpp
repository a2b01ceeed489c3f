// `cardiobo train`, `encode` and `decode` end to end on a 400-node heart with 2000 region-growing
// masks and a small network (hidden 64): the VAE file reads back with every field and agrees with
// the options given; a run resumed after epoch 1 (from a checkpoint, or from a finished file)
// reaches the parameters and Adam state of an uninterrupted run bit for bit; every class of bad
// input (another heart, a corrupt or mismatched checkpoint, latent dim 0, a missing dataset, an
// unwritable output) fails with one error line and leaves what exists untouched; encode and
// decode give the documented shapes. Then the learning criterion on real region-growing
// data (300 nodes, 20 000 masks): validation −ELBO falls by ≥ 50% from the untrained network and
// the held-out mean Dice is ≥ 0.75, at d = 2 and d = 5 (both printed).

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <unistd.h>

#include "cardiobo/learning/dataset.hpp"
#include "cardiobo/support/error.hpp"
#include "cardiobo/geometry/geometry.hpp"
#include "cardiobo/geometry/heart_identity.hpp"
#include "cardiobo/io/dataset_file.hpp"
#include "cardiobo/io/geometry_file.hpp"
#include "cardiobo/io/hdf5.hpp"
#include "cardiobo/io/heart_identity.hpp"
#include "cardiobo/io/simulation_file.hpp"
#include "cardiobo/io/vae_file.hpp"
#include "test_support.hpp"

namespace cardiobo {
namespace {

namespace fs = std::filesystem;
using test::expect_clean_failure;
using test::run_cardiobo;

using test::file_bytes;

/// One heart and dataset for the whole suite (~1 s), plus a second heart for the refusals.
class CliTrain : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    folder = new std::string(fs::temp_directory_path() / ("cardiobo_cli_train_" + std::to_string(::getpid())));
    fs::create_directories(*folder);
    heart = new std::string(*folder + "/heart.h5");
    other_heart = new std::string(*folder + "/other.h5");
    data = new std::string(*folder + "/train.h5");
    other_data = new std::string(*folder + "/other_train.h5");
    for (const auto& command : {"geometry -q --nodes 400 -o " + *heart, "geometry -q --nodes 420 -o " + *other_heart,
                                "dataset -q " + *heart + " -o " + *data + " --samples 2000 --seed 4",
                                "dataset -q " + *other_heart + " -o " + *other_data + " --samples 200"}) {
      const auto run = run_cardiobo(command);
      ASSERT_EQ(run.exit_code, 0) << command << "\n" << run.output;
    }
  }
  static void TearDownTestSuite() {
    fs::remove_all(*folder);
    for (std::string* s : {folder, heart, other_heart, data, other_data}) delete s;
  }
  void SetUp() override { dir = test::scratch_dir(); }

  /// `train` with the small network of this suite and @p extra flags.
  static test::CommandResult train(const std::string& output, const std::string& extra) {
    return run_cardiobo("train " + *heart + " " + *data + " -o " + output + " --hidden 64 --seed 3 " + extra);
  }

  static std::string *folder, *heart, *other_heart, *data, *other_data;
  std::string dir;
};
std::string *CliTrain::folder, *CliTrain::heart, *CliTrain::other_heart, *CliTrain::data, *CliTrain::other_data;

TEST_F(CliTrain, WritesAVaeFileThatReadsBackWithEveryField) {
  const std::string out = dir + "/vae.h5";
  const auto run = train(out, "--epochs 2 --batch 100 --latent-dim 3 --activation elu --validation 0.2");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("mean Dice"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("samples/s"), std::string::npos) << run.output;
  EXPECT_FALSE(test::temporary_left(out));
  EXPECT_FALSE(fs::exists(out + ".checkpoint.h5")) << "the checkpoint outlived a finished run";

  const VaeFile vae = read_vae_file(out);
  const HeartIdentity identity = heart_identity(read_geometry(*heart).heart);
  EXPECT_EQ(vae.heart, identity);
  const VaeArchitecture& a = vae.state.architecture;
  EXPECT_EQ(a.inputs, identity.nodes);
  EXPECT_EQ(a.hidden, 64);
  EXPECT_EQ(a.latent, 3);
  EXPECT_EQ(a.activation, VaeActivation::Elu);
  EXPECT_EQ(a.likelihood, VaeLikelihood::Bernoulli);
  EXPECT_EQ(vae.state.normalisation.theta_healthy, 0.15);
  EXPECT_EQ(vae.state.normalisation.theta_infarct, 0.5);
  EXPECT_EQ(static_cast<long>(vae.state.parameters.size()), a.parameter_count());
  EXPECT_EQ(vae.state.options.epochs, 2);
  EXPECT_EQ(vae.state.options.batch, 100);
  EXPECT_EQ(vae.state.options.validation_fraction, 0.2);
  EXPECT_EQ(vae.state.options.seed, 3u);
  EXPECT_EQ(vae.data.samples, 2000);
  EXPECT_EQ(vae.data.checksum, mask_checksum(read_dataset(*data, identity).mask_matrix()));
  // 1600 training rows in batches of 100: 16 Adam steps per epoch.
  EXPECT_EQ(vae.state.adam.step, 32);
  EXPECT_EQ(vae.state.epoch, 2);
  ASSERT_EQ(vae.state.curve.size(), 2u);
  for (const EpochRecord& r : vae.state.curve) {
    EXPECT_TRUE(std::isfinite(r.train.total()) && std::isfinite(r.validation.total()) && r.seconds > 0.0);
    EXPECT_EQ(r.validation.samples, 400);
  }
  EXPECT_LT(vae.state.curve[1].train.total(), vae.state.curve[0].train.total());

  ASSERT_TRUE(vae.priors.has_value());
  const VaePriors& p = *vae.priors;
  EXPECT_EQ(p.isotropic.components(), 1);
  EXPECT_EQ(p.post1.components(), 1);
  EXPECT_EQ(p.postk.components(), 10);
  EXPECT_EQ(p.postk.dimension(), 3);
  EXPECT_EQ(p.postk_assignments.size(), 1600u);
  ASSERT_FALSE(p.postk_objective.empty());
  for (size_t k = 1; k < p.postk_objective.size(); ++k) EXPECT_LE(p.postk_objective[k], p.postk_objective[k - 1] + 1e-12);
  ASSERT_TRUE(vae.evaluation.has_value());
  EXPECT_EQ(vae.evaluation->dice.size(), 400u);
  EXPECT_GT(vae.evaluation->mean_dice, 0.0);
  EXPECT_LE(vae.evaluation->mean_dice, 1.0);

  // The per-layer attributes that let Python slice /parameters (docs/file-formats.md).
  const h5::File file = h5::File::open_read(out);
  EXPECT_EQ(file.attribute_int("/layers/decoder_output", "inputs"), 64);
  EXPECT_EQ(file.attribute_int("/layers/decoder_output", "outputs"), identity.nodes);
  EXPECT_EQ(file.attribute_int("/layers/decoder_output", "bias_offset") + identity.nodes, a.parameter_count());
  EXPECT_EQ(file.attribute_string("/layers/encoder_head", "activation"), "none");
  EXPECT_EQ(file.attribute_string("/meta", "kind"), "vae");
  EXPECT_EQ(file.shape("/priors/postk/covariances"), (std::vector<std::uint64_t>{10, 3, 3}));
}

TEST_F(CliTrain, ResumedRunsEqualAnUninterruptedOne) {
  const std::string whole = dir + "/whole.h5", continued = dir + "/continued.h5", interrupted = dir + "/interrupted.h5";
  ASSERT_EQ(train(whole, "--epochs 2").exit_code, 0);
  // A finished VAE trained further: the file doubles as a checkpoint.
  ASSERT_EQ(train(continued, "--epochs 1").exit_code, 0);
  const auto further = train(continued, "--epochs 2 --resume");
  ASSERT_EQ(further.exit_code, 0) << further.output;
  EXPECT_NE(further.output.find("resuming"), std::string::npos) << further.output;
  // An interrupted run: the state after epoch 1 as the checkpoint it left behind.
  {
    ASSERT_EQ(train(interrupted, "--epochs 1").exit_code, 0);
    VaeFile checkpoint = read_vae_file(interrupted);
    checkpoint.priors.reset();
    checkpoint.evaluation.reset();
    write_vae_file(interrupted + ".checkpoint.h5", checkpoint);
    fs::remove(interrupted);
  }
  const auto resumed = train(interrupted, "--epochs 2 --resume");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_FALSE(fs::exists(interrupted + ".checkpoint.h5"));

  const VaeFile reference = read_vae_file(whole);
  for (const std::string& path : {continued, interrupted}) {
    SCOPED_TRACE(path);
    const VaeFile other = read_vae_file(path);
    EXPECT_TRUE(other.state.parameters == reference.state.parameters) << "parameters differ";
    EXPECT_EQ(other.state.adam.step, reference.state.adam.step);
    EXPECT_TRUE(other.state.adam.first_moment == reference.state.adam.first_moment);
    EXPECT_TRUE(other.state.adam.second_moment == reference.state.adam.second_moment);
    ASSERT_EQ(other.state.curve.size(), 2u);
    EXPECT_EQ(other.state.curve[1].validation.total(), reference.state.curve[1].validation.total());
    EXPECT_EQ(other.priors->postk.means.front(), reference.priors->postk.means.front());
    EXPECT_EQ(other.evaluation->mean_dice, reference.evaluation->mean_dice);
  }
}

TEST_F(CliTrain, CheckpointsThatDoNotFitAreRefusedAndKept) {
  const std::string out = dir + "/vae.h5", checkpoint = out + ".checkpoint.h5";
  std::ofstream(checkpoint) << "half a checkpoint\n";
  const std::string garbage = file_bytes(checkpoint);
  expect_clean_failure("train " + *heart + " " + *data + " -o " + out + " --hidden 64 --epochs 2 --resume",
                       {"vae.h5.checkpoint.h5", "not an HDF5 file"}, out);
  EXPECT_EQ(file_bytes(checkpoint), garbage) << "the corrupt checkpoint was changed";
  expect_clean_failure("train " + *heart + " " + *data + " -o " + out + " --hidden 64 --epochs 2",
                       {"vae.h5.checkpoint.h5", "--resume"}, out);

  // A valid checkpoint of another network or another seed is refused by name, and kept.
  ASSERT_EQ(train(dir + "/one.h5", "--epochs 1").exit_code, 0);
  VaeFile state = read_vae_file(dir + "/one.h5");
  state.priors.reset();
  state.evaluation.reset();
  write_vae_file(checkpoint, state);
  const std::string good = file_bytes(checkpoint);
  const std::string run = "train " + *heart + " " + *data + " -o " + out + " --epochs 2 --resume ";
  expect_clean_failure(run + "--hidden 32 --seed 3", {"vae.h5.checkpoint.h5", "/architecture@hidden", "--hidden"}, out);
  expect_clean_failure(run + "--hidden 64 --seed 4", {"/training@seed", "--seed"}, out);
  expect_clean_failure(run + "--hidden 64 --seed 3 --max-samples 1000", {"/meta@dataset_samples"}, out);
  expect_clean_failure(run + "--hidden 64 --seed 3 --latent-dim 5", {"/architecture@latent", "--latent-dim"}, out);
  EXPECT_EQ(file_bytes(checkpoint), good) << "a refused checkpoint was changed";
}

TEST_F(CliTrain, BadInputFailsWithOneLineAndNoOutput) {
  const std::string out = dir + "/vae.h5";
  const std::string run = "train " + *heart + " " + *data + " -o " + out + " --hidden 64";
  expect_clean_failure("train " + *heart + " " + *other_data + " -o " + out,
                       {"other_train.h5", "/meta@heart_checksum", "another heart"}, out);
  expect_clean_failure(run + " --latent-dim 0", {"--latent-dim 0", "at least 1"}, out);
  expect_clean_failure(run + " --epochs 0", {"--epochs 0", "at least 1"}, out);
  expect_clean_failure(run + " --validation 1", {"--validation 1", "[0, 1)"}, out);
  expect_clean_failure(run + " --activation relu", {"--activation", "relu"}, out);
  expect_clean_failure(run + " --likelihood poisson", {"--likelihood", "poisson"}, out);
  expect_clean_failure(run + " --device tpu", {"tpu"}, out);
  expect_clean_failure("train " + *heart + " " + dir + "/missing.h5 -o " + out, {"missing.h5", "no such file"}, out);
  expect_clean_failure("train " + *heart + " " + *heart + " -o " + out, {"heart.h5", "/meta/schema", "cardiobo.dataset"},
                       out);
  const std::string nowhere = dir + "/no/such/folder/vae.h5";
  expect_clean_failure("train " + *heart + " " + *data + " -o " + nowhere, {"does not exist"}, nowhere);
  expect_clean_failure("train " + *heart + " " + *data + " -o " + *data, {"is an input"});
  // Sizes that cannot fit: refused by name before anything is allocated (std::bad_alloc, or a
  // signed overflow in the layer offsets, before).
  expect_clean_failure("train " + *heart + " " + *data + " -o " + dir + "/big.h5 --hidden 100000000",
                       {"VAE architecture", "hidden 100000000", "parameters, more than"}, dir + "/big.h5");
  expect_clean_failure("train " + *heart + " " + *data + " -o " + dir + "/big.h5 --hidden 5000000000",
                       {"VAE architecture", "hidden 5000000000"}, dir + "/big.h5");
  expect_clean_failure("train " + *heart + " " + *data + " -o " + dir + "/big.h5 --latent-dim 1000000000",
                       {"VAE architecture", "latent 1000000000"}, dir + "/big.h5");
  expect_clean_failure("dataset " + *heart + " -o " + dir + "/big.h5 --samples 1000000000000",
                       {"--samples 1000000000000", "GB of masks"}, dir + "/big.h5");

  // A dataset whose masks are all empty (hand-edited) is refused before any training.
  const std::string empty = dir + "/empty.h5";
  fs::copy_file(*data, empty);
  {
    h5::File file = h5::File::open_write(empty);
    std::vector<std::uint64_t> dims;
    std::vector<std::uint8_t> masks = file.read<std::uint8_t>("/masks", &dims);
    std::fill(masks.begin(), masks.end(), 0);
    file.remove("/masks");
    file.write("/masks", masks.data(), dims);
  }
  expect_clean_failure("train " + *heart + " " + empty + " -o " + out, {"empty.h5", "/masks", "empty mask"}, out);
}

TEST_F(CliTrain, EncodeAndDecodeRoundTrip) {
  const std::string vae = dir + "/vae.h5", codes = dir + "/codes.h5", theta = dir + "/theta.h5",
                    theta_codes = dir + "/theta_codes.h5";
  ASSERT_EQ(train(vae, "--epochs 1").exit_code, 0);
  {
    // A VAE file claiming 2^40 hidden units is refused by name (the layer offsets overflowed).
    const std::string damaged = dir + "/damaged.h5";
    std::filesystem::copy_file(vae, damaged, std::filesystem::copy_options::overwrite_existing);
    h5::File::open_write(damaged).set_attribute("/architecture", "hidden", static_cast<std::int64_t>(1) << 40);
    EXPECT_THROW(
        {
          try {
            read_vae_file(damaged);
          } catch (const FileError& e) {
            EXPECT_NE(std::string(e.what()).find(damaged + ": /architecture: VAE architecture"), std::string::npos)
                << e.what();
            throw;
          }
        },
        FileError);
  }
  const auto encoded = run_cardiobo("encode " + vae + " " + *data + " -o " + codes);
  ASSERT_EQ(encoded.exit_code, 0) << encoded.output;
  const long nodes = read_geometry(*heart).heart.size();
  {
    const h5::File file = h5::File::open_read(codes);
    EXPECT_EQ(h5::read_meta(file).schema, kCodesSchema);
    EXPECT_EQ(file.shape("/codes/mean"), (std::vector<std::uint64_t>{2000, 2}));
    EXPECT_EQ(file.shape("/codes/log_variance"), (std::vector<std::uint64_t>{2000, 2}));
    const InfarctDataset dataset = read_dataset(*data, heart_identity(read_geometry(*heart).heart));
    EXPECT_EQ(file.read<double>("/samples/size_fraction"), dataset.size_fraction);
    EXPECT_EQ(file.read<std::uint8_t>("/samples/dominant_segment"), dataset.dominant_segment);
    EXPECT_EQ(read_heart_identity(file), dataset.heart);
  }
  const auto decoded = run_cardiobo("decode " + *heart + " " + vae + " --z 0.3,-1.2 --z=-2,0.5 --z 0,0 -o " + theta);
  ASSERT_EQ(decoded.exit_code, 0) << decoded.output;
  const MatrixRM fields = read_theta(theta, heart_identity(read_geometry(*heart).heart));
  ASSERT_EQ(fields.cols(), 3);
  EXPECT_GE(fields.minCoeff(), 0.15);
  EXPECT_LE(fields.maxCoeff(), 0.5);
  {
    // The same points from a file (comments, blank lines, spaces or commas) decode to the same fields.
    const std::string points = dir + "/points.txt", from_file = dir + "/theta_file.h5";
    std::ofstream(points) << "# z1 z2\n0.3 -1.2\n\n-2,0.5   # second\n";
    const auto run = run_cardiobo("decode " + *heart + " " + vae + " --z-file " + points + " --z 0,0 -o " + from_file);
    ASSERT_EQ(run.exit_code, 0) << run.output;
    const MatrixRM file_fields = read_theta(from_file, heart_identity(read_geometry(*heart).heart));
    ASSERT_EQ(file_fields.cols(), 3);
    EXPECT_EQ(file_fields.col(0), fields.col(2));  // the --z points come first
    EXPECT_EQ(file_fields.col(1), fields.col(0));
    EXPECT_EQ(file_fields.col(2), fields.col(1));
    std::ofstream(dir + "/bad_points.txt") << "0.3,-1.2\n# fine\n0.5,x\n";
    expect_clean_failure("decode " + *heart + " " + vae + " --z-file " + dir + "/bad_points.txt -o " + dir + "/refused.h5",
                         {"bad_points.txt:3", "'x' is not a finite number"}, dir + "/refused.h5");
    expect_clean_failure("decode " + *heart + " " + vae + " --z-file " + dir + "/missing.txt -o " + dir + "/refused.h5",
                         {"missing.txt", "cannot be read"}, dir + "/refused.h5");
  }
  const auto theta_run = run_cardiobo("encode " + vae + " --theta " + theta + " -o " + theta_codes);
  ASSERT_EQ(theta_run.exit_code, 0) << theta_run.output;
  EXPECT_EQ(h5::File::open_read(theta_codes).shape("/codes/mean"), (std::vector<std::uint64_t>{3, 2}));

  const std::string out = dir + "/refused.h5";
  expect_clean_failure("decode " + *other_heart + " " + vae + " --z 0,0 -o " + out,
                       {"vae.h5", "/meta@heart_checksum", "another heart"}, out);
  expect_clean_failure("encode " + vae + " " + *other_data + " -o " + out, {"other_train.h5", "another heart"}, out);
  expect_clean_failure("decode " + *heart + " " + vae + " --z 0.3 -o " + out, {"--z \"0.3\"", "2 dimensions"}, out);
  expect_clean_failure("decode " + *heart + " " + vae + " --z 0.3,x -o " + out, {"'x' is not a finite number"}, out);
  expect_clean_failure("decode " + *heart + " " + *data + " --z 0,0 -o " + out, {"train.h5", "cardiobo.vae"}, out);
}

TEST_F(CliTrain, HelpNamesEveryOption) {
  const auto help = run_cardiobo("train --help");
  EXPECT_EQ(help.exit_code, 0);
  for (const char* option : {"--latent-dim", "--epochs", "--batch", "--hidden", "--activation", "--likelihood",
                             "--validation", "--seed", "--resume", "--device", "--max-samples", "-o,--output"}) {
    EXPECT_NE(help.output.find(option), std::string::npos) << option << "\n" << help.output;
  }
}

// ---- the learning criterion on region-growing data ----------------------------------------------

class CliTrainLearning : public ::testing::TestWithParam<long> {};

TEST_P(CliTrainLearning, RegionGrowingMasksAreReconstructed) {
  // The paper's model (sigmoid, Bernoulli, Adam 1e-3) with hidden layers of 128 and batches of 64,
  // on 20 000 masks of the default mixture (half random, half compact growth) of a 300-node heart:
  // about 17 s of one core per latent size. With 5 000 masks the held-out Dice stays at 0.70–0.72
  // however long or wide the network (the paper's 512 units, 85 epochs: 0.72, with a train/held-out
  // gap), so the data, not the optimiser, limit it there; docs/vae.md has the figures.
  const long latent = GetParam();
  const std::string dir = test::scratch_dir();
  const std::string heart = dir + "/heart.h5", data = dir + "/train.h5", out = dir + "/vae.h5";
  ASSERT_EQ(run_cardiobo("geometry -q --nodes 300 -o " + heart).exit_code, 0);
  ASSERT_EQ(run_cardiobo("dataset -q " + heart + " -o " + data + " --samples 20000 --seed 7").exit_code, 0);
  const auto run = run_cardiobo("train " + heart + " " + data + " -o " + out + " --latent-dim " +
                                std::to_string(latent) + " --hidden 128 --batch 64 --epochs 50 --seed 2");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const VaeFile vae = read_vae_file(out);

  // The untrained network's validation loss, from the same initialisation and split.
  auto engine = make_vae_engine(cpu_device(), vae.state.architecture, Precision::Float32, vae.adam);
  engine->load_data(MaskMatrix(read_dataset(data, vae.heart).mask_matrix()));
  const VaeState initial = initial_vae_state(vae.state.architecture, vae.state.options);
  engine->set_parameters(initial.parameters);
  const BatchLoss untrained = engine->evaluate(split_data(20000, vae.state.options).validation, NoiseKey{2, 0});
  const BatchLoss& trained = vae.state.curve.back().validation;
  double seconds = 0.0;
  for (const EpochRecord& r : vae.state.curve) seconds += r.seconds;
  std::printf("d = %ld: validation −ELBO %.2f → %.2f (reconstruction %.2f + KL %.2f), held-out mean Dice %.4f, "
              "%.1f s of training\n",
              latent, untrained.total(), trained.total(), trained.reconstruction, trained.kl,
              vae.evaluation->mean_dice, seconds);
  RecordProperty("dice", std::to_string(vae.evaluation->mean_dice));
  EXPECT_EQ(trained.samples, 2000);
  EXPECT_LE(trained.total(), 0.5 * untrained.total());
  EXPECT_GE(vae.evaluation->mean_dice, 0.75);
}

INSTANTIATE_TEST_SUITE_P(Latent, CliTrainLearning, ::testing::Values(2L, 5L),
                         [](const auto& info) { return "d" + std::to_string(info.param); });

}  // namespace
}  // namespace cardiobo
