#include "model_fixture.h"

#include <cstdlib>
#include <filesystem>

namespace ep::test {

void ModelFixtureTest::open_fixture(const char* env, const char* model_name) {
  VkTest::SetUp();
  if (HasFatalFailure() || IsSkipped()) return;
  const char* d = std::getenv(env);
  dir_ = d ? d : "";
  if (dir_.empty() || !std::filesystem::exists(dir_ + "/" + model_name)) {
    GTEST_SKIP() << "no parity fixture (" << env << "/" << model_name << ")";
  }
  auto m = model::ModelFile::open(dir_ + "/" + model_name);
  ASSERT_TRUE(m.has_value()) << m.status().message();
  model_ = std::make_unique<model::ModelFile>(std::move(m).value());
  source_ = std::make_unique<perception::ModelTensorSource>(*model_);
}

}  // namespace ep::test
