// Gradient check of a module (layer or model): its data inputs through the generic gradcheck,
// and every parameter by central differences on the ParamStore itself (modules read parameters
// through Parameter::var leaves that alias the store, so the store gradient is what training
// uses). Spectral-norm state ("*.weight_u") is skipped: it is not a parameter.
#pragma once

#include "autograd/params.hpp"
#include "tests/gradcheck.hpp"

namespace suhmo::test {

/// Fails the current Catch2 test on the first mismatch. At most `max_params` parameter scalars
/// are checked (a seeded sample beyond that).
void check_module(const std::string& name, ad::ParamStore& store, const std::vector<Mat>& data, const GradFn& module,
                  std::size_t max_params = 300);

}  // namespace suhmo::test
