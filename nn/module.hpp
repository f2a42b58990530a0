// Module: a named group of parameters in a ParamStore (micrograd's Module, llm.c's flat buffer).
// Layers register their parameters under "<module name>.<local name>", so a checkpoint or a
// PyTorch state dict maps onto them by name.
#pragma once

#include <random>
#include <string>

#include "autograd/params.hpp"

SUHMO_BEGIN
namespace nn {

using ad::Parameter;
using ad::ParamStore;
using ad::Var;
using Rng = std::mt19937_64;

class Module {
 public:
  Module(ParamStore& store, std::string name) : store_(&store), name_(std::move(name)) {}
  const std::string& name() const { return name_; }
  ParamStore& store() const { return *store_; }
  /// The full name of a child module or parameter.
  std::string child(const std::string& local) const { return name_.empty() ? local : name_ + "." + local; }

 protected:
  Parameter add_param(const std::string& local, Index rows, Index cols) { return store_->add(child(local), rows, cols); }

 private:
  ParamStore* store_;
  std::string name_;
};

/// Fills `m` with U(-bound, bound).
void fill_uniform(MatMap m, Real bound, Rng& rng);
/// Fills `m` with N(0, stddev^2).
void fill_normal(MatMap m, Real stddev, Rng& rng);

}  // namespace nn
SUHMO_END
