// The base of the parity tests that read a reference fixture (make_*_fixture.py): the fixture
// folder from an environment variable, its model file opened, the reference's dumps by name.
#pragma once

#include <memory>
#include <string>

#include "embodied/model/model_file.h"
#include "embodied/perception/model_source.h"
#include "support/vk_fixture.h"

namespace ep::test {

class ModelFixtureTest : public VkTest {
 protected:
  // Call from SetUp: reads the folder from `env`, skips the test when it or `model_name` in it is
  // absent (no ../shared/data: the fixture step skipped too), and opens the model.
  void open_fixture(const char* env, const char* model_name);
  // DIR/dump/NAME.npy
  std::string dump(const std::string& name) const { return dir_ + "/dump/" + name + ".npy"; }

  std::string dir_;
  std::unique_ptr<model::ModelFile> model_;
  std::unique_ptr<perception::ModelTensorSource> source_;
};

}  // namespace ep::test
