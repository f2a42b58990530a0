#include "apps/run_data.hpp"

#include <cstdio>
#include <filesystem>
#include <set>

#include "apps/run_dir.hpp"
#include "data/dataset.hpp"
#include "data/split.hpp"
#include "data/synth.hpp"

namespace suhmo::cli {

namespace fs = std::filesystem;

namespace {

std::string absolute(const std::string& dir) {
  std::error_code ec;
  fs::path p = fs::weakly_canonical(fs::absolute(dir), ec);
  return ec ? fs::absolute(dir).lexically_normal().string() : p.string();
}

std::string synthetic_dir(const std::string& run) {
  const std::string dir = synth_data_path(run);
  if (!fs::exists(dir + "/manifest.csv")) {
    data::SynthSummary s = data::write_synthetic_dataset(dir, data::SynthOptions{});
    std::printf("built-in synthetic data: %d clips of %d frames in %s\n", s.clips, s.frames, dir.c_str());
  }
  return dir;
}

std::string share_text(double share) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", share);
  return buf;
}

RunData load(const std::string& dir, const std::string& origin, const std::string& split) {
  if (!fs::is_directory(dir)) throw std::runtime_error("--data " + dir + ": no such dataset folder");
  RunData d;
  d.dir = absolute(dir);
  d.origin = origin;
  d.train = data::load_dataset(d.dir, split);
  d.fingerprint = data::dataset_fingerprint(d.dir);
  return d;
}

void apply_split(RunData& d, data::ValidationSplit s) {
  d.train = std::move(s.train);
  d.validation = std::move(s.validation);
  d.validation_identities = std::move(s.validation_identities);
}

}  // namespace

RunData prepare_new_run_data(const RunDataRequest& r, const std::string& run) {
  if (r.validation_share) {
    try {
      data::validation_identity_count(*r.validation_share, 1);
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    }
  }
  RunData d;
  if (!r.data) {
    const DataLocation where = default_data();
    d = load(where.path, where.origin, r.split);
  } else if (*r.data == kSyntheticData) {
    d = load(synthetic_dir(run), "built-in synthetic data", r.split);
  } else {
    d = load(*r.data, "--data", r.split);
  }
  double share = 0;
  if (r.validation_share) {
    share = *r.validation_share;
  } else {
    // The default needs people to hold out and people left to train on; a folder without
    // identities (or with one person) simply trains on everything.
    std::set<std::string> ids;
    bool anonymous = false;
    for (const Track& t : d.train) ids.insert(t.identity), anonymous |= t.identity.empty();
    if (!anonymous && ids.size() >= 2) share = r.default_share;
  }
  try {
    apply_split(d, data::split_validation(std::move(d.train), share, d.dir));
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  d.validation_share = share;
  return d;
}

RunData prepare_resumed_run_data(const RunDataRequest& r, const std::string& run, const nn::Checkpoint& c) {
  const std::string file = checkpoint_path(run);
  const auto recorded = c.extra.find(kRunDataKey);
  if (r.validation_share) throw UsageError("--validation-share cannot change on --resume (the run's split is in its checkpoint)");
  if (recorded == c.extra.end()) {
    // A run from before the data was recorded: it can only continue on data named again.
    if (!r.data) throw UsageError(file + " does not record its dataset; give the --data it was trained on");
    RunData d = *r.data == kSyntheticData ? load(synthetic_dir(run), "built-in synthetic data", r.split)
                                          : load(*r.data, "--data", r.split);
    return d;
  }
  const std::string recorded_dir = recorded->second;
  std::string dir = recorded_dir;
  if (r.data) {
    const std::string given = *r.data == kSyntheticData ? absolute(synth_data_path(run)) : absolute(*r.data);
    if (given != recorded_dir) {
      if (!r.allow_other_data)
        throw UsageError("--data " + *r.data + " differs from the run's dataset " + recorded_dir + " (recorded in " + file +
                         "); resume without --data, train into another --out, or add --resume-on-other-data to continue on it");
      dir = given;
    }
  }
  if (dir != recorded_dir && *r.data == kSyntheticData) synthetic_dir(run);  // written when first asked for
  if (dir == recorded_dir && !fs::is_directory(dir))
    throw std::runtime_error(file + ": the run's dataset " + dir +
                             " no longer exists; give the --data to continue on, with --resume-on-other-data");
  RunData d = load(dir, dir != recorded_dir ? "--data, other than the run's (--resume-on-other-data)" : r.data ? "--data" : "the run's dataset",
                   r.split);
  const auto fingerprint = c.extra.find(kRunDataFingerprintKey);
  if (dir == recorded_dir && fingerprint != c.extra.end() && fingerprint->second != d.fingerprint) {
    if (!r.allow_other_data)
      throw std::runtime_error("the run's dataset " + dir + " has changed since " + file + " was written (fingerprint " +
                               d.fingerprint + ", recorded " + fingerprint->second +
                               "); train into another --out, or add --resume-on-other-data to continue on it as it is now");
    d.origin = "the run's dataset, changed since the checkpoint (--resume-on-other-data)";
  }
  const auto held_out = c.extra.find(kRunValidationKey);
  const std::vector<std::string> ids = held_out == c.extra.end() ? std::vector<std::string>{} : data::parse_identities(held_out->second);
  apply_split(d, data::split_validation(std::move(d.train), ids, dir));
  return d;
}

void record_run_data(nn::Checkpoint& c, const RunData& d) {
  c.extra[kRunDataKey] = d.dir;
  c.extra[kRunDataFingerprintKey] = d.fingerprint;
  c.extra[kRunValidationKey] = data::join_identities(d.validation_identities);
}

}  // namespace suhmo::cli
