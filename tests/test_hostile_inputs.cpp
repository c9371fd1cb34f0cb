// Hostile inputs (issue 13): FIFOs and devices where files are expected, sizes and config
// values that would allocate or scan without bound, duplicate YAML keys. Each gives a clear
// seqloc::Error naming the file or field - never a hang, an "internal error" or a replaced
// device.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <regex>
#include <sstream>

#include "engine/localizer_config.hpp"
#include "engine/query_stream.hpp"
#include "eval/eval_baselines.hpp"
#include "eval/eval_truth.hpp"
#include "fabmap/config.hpp"
#include "fabmap/model.hpp"
#include "features/describer.hpp"
#include "features/descriptor_config.hpp"
#include "io/npy.hpp"
#include "io/text_descriptors.hpp"
#include "maps/map_config.hpp"
#include "maps/map_io.hpp"
#include "maps/positions.hpp"
#include "test_util.hpp"

namespace seqloc {
namespace {

namespace fs = std::filesystem;
using test::error_message;
using test::TempDir;

const std::string kDefault = std::string(SEQLOC_SOURCE_DIR) + "/configs/default.yaml";

std::string fifo(const TempDir& dir, const std::string& name) {
  const std::string p = dir.file(name);
  EXPECT_EQ(::mkfifo(p.c_str(), 0600), 0);
  return p;
}

// The default config with `key: value` in place of the key's line.
std::string config_with(const TempDir& dir, const std::string& key, const std::string& value) {
  std::string text = test::slurp(kDefault);
  text = std::regex_replace(text, std::regex("\n(  " + key + "): [^\n]*"), "\n$1: " + value);
  const std::string p = dir.file("c.yaml");
  std::ofstream(p) << text;
  return p;
}

TEST(HostileInputs, FifosAsInputsAreRefusedWithoutHanging) {
  TempDir dir;
  const std::string f = fifo(dir, "pipe.npy");
  EXPECT_NE(error_message([&] { read_npy_descriptors(f); }).find(f + ": not a regular file"),
            std::string::npos);
  EXPECT_NE(error_message([&] { load_localizer_config(f); }).find("not a regular file"),
            std::string::npos);
  EXPECT_NE(error_message([&] { read_pose_table(f); }).find("not a regular file"),
            std::string::npos);
  EXPECT_NE(error_message([&] { read_text_matrix(f); }).find("not a regular file"),
            std::string::npos);
  EXPECT_NE(error_message([&] { truth_from_csv(f, 0, 10); }).find("not a regular file"),
            std::string::npos);
  std::istringstream none;
  EXPECT_NE(error_message([&] { open_query_stream(f, none); }).find("not a regular file"),
            std::string::npos);
  // A FIFO as a map's manifest.
  fs::create_directory(dir.file("map"));
  ASSERT_EQ(::mkfifo(dir.file("map/manifest.yaml").c_str(), 0600), 0);
  EXPECT_NE(error_message([&] { load_map(dir.file("map")); }).find("not a regular file"),
            std::string::npos);
}

TEST(HostileInputs, AFifoInAnImageListIsAnUnreadableImage) {
  TempDir dir;
  const std::string f = fifo(dir, "frame.png");
  const Describer d{DescriptorConfig{}};
  const std::string msg = error_message([&] { describe_images(d, {f}); });
  EXPECT_NE(msg.find(f + ": not a regular file"), std::string::npos) << msg;
}

TEST(HostileInputs, OutputsNeverReplaceADeviceOrFifo) {
  TempDir dir;
  const std::string f = fifo(dir, "out.npy");
  const DescriptorMatrix m = test::random_codes(2, 64, 1);
  EXPECT_NE(error_message([&] { write_npy(f, m); }).find(f + ": exists and is not a regular file"),
            std::string::npos);
  struct stat st {};
  ASSERT_EQ(::stat(f.c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode));
  EXPECT_NE(error_message([&] { write_npy("/dev/null", m); }).find("refusing to replace it"),
            std::string::npos);
  ASSERT_EQ(::stat("/dev/null", &st), 0);
  EXPECT_TRUE(S_ISCHR(st.st_mode));
}

TEST(HostileInputs, DuplicateYamlKeysAreAnError) {
  TempDir dir;
  std::string text = test::slurp(kDefault);
  text += "map:\n  correspondence_radius_m: 5\n";
  std::ofstream(dir.file("dup.yaml")) << text;
  const std::string msg = error_message([&] { load_localizer_config(dir.file("dup.yaml")); });
  EXPECT_NE(msg.find("key 'map' appears twice"), std::string::npos) << msg;
  std::ofstream(dir.file("dup2.yaml")) << std::regex_replace(
      test::slurp(kDefault), std::regex("\n  max_nodes: "), "\n  max_nodes: 8\n  max_nodes: ");
  EXPECT_NE(error_message([&] { load_localizer_config(dir.file("dup2.yaml")); })
                .find("key 'max_nodes' appears twice"),
            std::string::npos);
  // The shipped configs have none.
  for (const char* c : {"default.yaml", "constant-speed.yaml", "fabmap.yaml", "fabmap-stack.yaml"})
    EXPECT_NO_THROW(load_yaml_file(std::string(SEQLOC_SOURCE_DIR) + "/configs/" + c, "config"));
}

TEST(HostileInputs, ConfigValuesOutOfRangeNameTheField) {
  TempDir dir;
  const struct {
    const char* key;
    const char* value;
  } cases[] = {{"max_nodes", "1000000000000"},
               {"relocalization_candidates", "1000000000"},
               {"normalisation_window", "1000000000"}};
  for (const auto& c : cases) {
    const std::string msg = error_message([&] { load_localizer_config(config_with(dir, c.key, c.value)); });
    EXPECT_NE(msg.find(std::string("localizer.") + c.key), std::string::npos) << msg;
    EXPECT_NE(msg.find("over the limit"), std::string::npos) << msg;
  }
  const std::string msg =
      error_message([&] { load_descriptor_config(config_with(dir, "ldb_bits", "/etc")); });
  EXPECT_NE(msg.find("descriptor.ldb_bits"), std::string::npos) << msg;
  EXPECT_NE(msg.find("/etc: is a folder"), std::string::npos) << msg;
}

TEST(HostileInputs, SizesFromInputAreBoundedBeforeAllocating) {
  TempDir dir;
  std::ofstream(dir.file("t.csv")) << "query_index,matching_ref_indices\n1000000000000,1\n";
  EXPECT_NE(error_message([&] { truth_from_csv(dir.file("t.csv"), 0, 10); }).find("over the limit"),
            std::string::npos);
  // ABLE-M's sequence length beyond the drive: refused, not 7 GB of streams.
  Map map = [] {
    DescriptorSpec s;
    s.kind = DescriptorKind::Binary;
    s.dims = 64;
    s.method = "external";
    Map m(s, PositionFrame{});
    SequenceParts p;
    p.name = "a";
    p.descriptors = test::random_codes(20, 64, 2);
    m.add_sequence(Sequence(std::move(p)));
    return m;
  }();
  const DescriptorMatrix q = test::random_codes(10, 64, 3);
  EXPECT_NE(error_message([&] { run_ablem(map, q, 1000000); }).find("longer than the 10 queries"),
            std::string::npos);
}

// Inputs the fuzz targets found (tests/fuzz_regressions/): a clear seqloc::Error, where
// they once escaped as another exception ("internal error").
const std::string kRegressions = std::string(SEQLOC_SOURCE_DIR) + "/tests/fuzz_regressions/";

TEST(FuzzRegressions, AFabMapModelWhoseRootIsNotAMapping) {
  const std::string f = kRegressions + "fabmap_model/root-not-a-mapping.fabmap";
  const std::string msg = error_message([&] { fabmap::FabMapModel::load(f); });
  EXPECT_EQ(msg.rfind(f + ":", 0), 0u) << msg;
  EXPECT_NE(msg.find("not a seqloc-fabmap-model file"), std::string::npos) << msg;
}

TEST(FuzzRegressions, AFabMapModelOpenCvsParserCannotSize) {
  const std::string f = kRegressions + "fabmap_model/length-error.fabmap";
  const std::string msg = error_message([&] { fabmap::FabMapModel::load(f); });
  EXPECT_EQ(msg.rfind(f + ":", 0), 0u) << msg;
}

TEST(FuzzRegressions, FabMapModelsTheYamlParsersWouldLoopOn) {
  // OpenCV's YAML reader never returns on the first text, and yaml-cpp's parser, asked for
  // one document after another, never ends on the second; so each load runs in a child
  // process: it must end (within two minutes; it takes milliseconds) with a clear error.
  for (const char* name : {"opencv-yaml-hang.fabmap", "yaml-cpp-endless-documents.fabmap"}) {
    const std::string f = kRegressions + "fabmap_model/" + name;
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      const std::string msg = error_message([&] { fabmap::FabMapModel::load(f); });
      ::_exit(msg.rfind(f + ":", 0) == 0 && msg.find("not a seqloc-fabmap-model") != std::string::npos
                  ? 0
                  : 3);
    }
    int status = 0;
    pid_t done = 0;
    for (int i = 0; i < 1200 && done == 0; ++i) {
      done = ::waitpid(child, &status, WNOHANG);
      if (done == 0) ::usleep(100000);
    }
    if (done == 0) {
      ::kill(child, SIGKILL);
      ::waitpid(child, &status, 0);
      ADD_FAILURE() << f << ": the load did not return";
      continue;
    }
    ASSERT_TRUE(WIFEXITED(status)) << f;
    EXPECT_EQ(WEXITSTATUS(status), 0) << f << ": the message did not name the file and problem";
  }
}

TEST(FuzzRegressions, AConfigKeyThatIsAMapping) {
  const std::string f = kRegressions + "config/complex-key.yaml";
  const std::string msg = error_message([&] { load_descriptor_config(f); });
  EXPECT_NE(msg.find("a key must be a plain name"), std::string::npos) << msg;
  EXPECT_NE(msg.find(f), std::string::npos) << msg;
}

TEST(FuzzRegressions, AMapSectionKeyThatIsAList) {
  const std::string f = kRegressions + "config/map-complex-key.yaml";
  const std::string msg = error_message([&] { load_map_config(f); });
  EXPECT_NE(msg.find("a key must be a plain name"), std::string::npos) << msg;
  EXPECT_NE(msg.find(f), std::string::npos) << msg;
}

TEST(FuzzRegressions, AConfigSectionNameThatIsAMapping) {
  const std::string f = kRegressions + "config/complex-section-name.yaml";
  const std::string msg = error_message([&] { load_localizer_config(f); });
  EXPECT_EQ(msg.rfind(f + ": ", 0), 0u) << msg;
}

TEST(FuzzRegressions, AManifestValueYamlCannotConvert) {
  TempDir dir;
  fs::create_directory(dir.file("map"));
  fs::copy_file(kRegressions + "map_manifest/metadata-bad-conversion.yaml",
                dir.file("map/manifest.yaml"));
  const std::string msg = error_message([&] { load_map(dir.file("map")); });
  EXPECT_EQ(msg.rfind(dir.file("map/manifest.yaml") + ": ", 0), 0u) << msg;
}


// The config fuzz target parses each input once and feeds the root to every section
// reader (fuzz/fuzz_config.cpp); that covers the load_* functions only while each one is
// load_yaml_file + its *_from_root. Both paths must give the same config or the same error.
TEST(FuzzRegressions, ConfigFromOneParseEqualsEachLoad) {
  TempDir dir;
  std::vector<std::string> files;
  for (const char* c : {"default.yaml", "constant-speed.yaml", "fabmap.yaml", "fabmap-stack.yaml"})
    files.push_back(std::string(SEQLOC_SOURCE_DIR) + "/configs/" + c);
  for (const auto& e : fs::directory_iterator(kRegressions + "config")) files.push_back(e.path());
  for (const auto& [key, value] : {std::pair<const char*, const char*>{"max_nodes", "1000000000000"},
                                   {"ldb_bits", "/etc"}, {"method", "thumbnail"}}) {
    files.push_back(dir.file(std::string(key) + ".yaml"));
    fs::rename(config_with(dir, key, value), files.back());
  }
  const auto outcome = [](auto&& read) -> std::string {
    try {
      return "ok " + read();
    } catch (const Error& e) {
      return std::string("error ") + e.what();
    }
  };
  std::size_t loaded = 0;
  for (const auto& f : files) {
    SCOPED_TRACE(f);
    YAML::Node root;
    try {
      root = load_yaml_file(f, "config file");
    } catch (const Error&) {
      continue;  // neither path gets further than load_yaml_file
    }
    const auto localizer = [](const LocalizerConfig& c) {
      return c.descriptor.method + " " + std::to_string(c.search.max_nodes) + " " +
             std::to_string(c.search.normalisation_window) + " " + c.candidate_index;
    };
    EXPECT_EQ(outcome([&] { return localizer(load_localizer_config(f)); }),
              outcome([&] { return localizer(localizer_config_from_root(root, f)); }));
    EXPECT_EQ(outcome([&] { return load_descriptor_config(f).method; }),
              outcome([&] { return descriptor_config_from_root(root, f).method; }));
    EXPECT_EQ(outcome([&] { return std::to_string(load_map_config(f).correspondence_radius_m); }),
              outcome([&] { return std::to_string(map_config_from_root(root, f).correspondence_radius_m); }));
    EXPECT_EQ(outcome([&] { return std::to_string(fabmap::load_fabmap_config(f).vocabulary.words); }),
              outcome([&] { return std::to_string(fabmap::fabmap_config_from_root(root, f).vocabulary.words); }));
    ++loaded;
  }
  EXPECT_GE(loaded, 6u);
}

}  // namespace
}  // namespace seqloc
