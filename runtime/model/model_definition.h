// Model definitions (models/<kind>.json): the hyper-parameters of a variant without its weights,
// for planning a model that was not converted (embodied run --plan).
#pragma once

#include <string>

#include "embodied/core/status.h"
#include "embodied/model/hyper_table.h"

namespace ep::model {

// `spec` is PATH or PATH:VARIANT (default variant "official"); the definition's `kind` must be
// `kind`. The `hyper` object with the variant's members on top, typed as a model file's.
Expected<HyperTable> read_definition_hyper(const std::string& spec, const std::string& kind);

}  // namespace ep::model
