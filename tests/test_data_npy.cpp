// Tests of the .npy reader/writer: round trips and every malformed-file case the reader refuses.
#include <catch2/catch.hpp>

#include <filesystem>
#include <string>
#include <unistd.h>

#include "data/npy.hpp"
#include "tests/temp_dir.hpp"

using namespace suhmo::data;

namespace {

// A .npy file with an arbitrary header dict (padded and newline-terminated) and payload.
std::string npy_bytes(const std::string& dict, const std::string& payload, int major = 1) {
  std::string header = dict + "\n";
  std::string out = std::string("\x93NUMPY", 6) + static_cast<char>(major) + '\0';
  const std::size_t len = header.size();
  for (int i = 0; i < (major == 1 ? 2 : 4); ++i) out += static_cast<char>((len >> (8 * i)) & 0xff);
  return out + header + payload;
}

std::string floats(std::size_t n) { return std::string(4 * n, '\0'); }

std::string parse_error(const std::string& bytes) {
  try {
    parse_npy(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size(), "mem.npy");
  } catch (const NpyError& e) {
    return e.what();
  }
  return "no error";
}

const std::string kGood = "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }";

std::string temp_path(const std::string& name) { return (suhmo::test::temp_dir("npy") / name).string(); }

}  // namespace

TEST_CASE("npy: float32 and float64 round trip through a file", "[data]") {
  const std::vector<float> f{1.5f, -2.25f, 3e-5f, 0.f, 7.f, -1e6f};
  const std::string path32 = temp_path("f32.npy");
  write_npy(path32, {3, 2}, f.data());
  const NpyArray a = read_npy(path32);
  CHECK(a.shape == std::vector<std::size_t>{3, 2});
  for (std::size_t i = 0; i < f.size(); ++i) CHECK(a.data[i] == static_cast<double>(f[i]));

  const std::vector<double> d{0.1, 1.0 / 3.0, -1e300, 42};
  const std::string path64 = temp_path("f64.npy");
  write_npy(path64, {2, 1, 2}, d.data());
  const NpyArray b = read_npy(path64);
  CHECK(b.shape == std::vector<std::size_t>{2, 1, 2});
  CHECK(b.data == d);
  for (const auto& e : std::filesystem::directory_iterator(std::filesystem::path(path64).parent_path()))
    CHECK(e.path().filename().string().find(".tmp") == std::string::npos);
  std::filesystem::remove(path32);
  std::filesystem::remove(path64);
}

TEST_CASE("npy: the written header is numpy's layout, 64-byte aligned", "[data]") {
  const float x[4] = {1, 2, 3, 4};
  const std::string bytes = encode_npy({4}, x);
  CHECK((bytes.size() - 16) % 64 == 0);
  CHECK(bytes.find("{'descr': '<f4', 'fortran_order': False, 'shape': (4,), }") == 10);
  const std::string bytes3 = encode_npy({1, 68, 2}, std::vector<float>(136).data());
  CHECK(bytes3.find("'shape': (1, 68, 2), }") != std::string::npos);
}

TEST_CASE("npy: versions 2.0 and 3.0 and 0-d arrays are read", "[data]") {
  const std::string payload = floats(6);
  CHECK(parse_error(npy_bytes(kGood, payload, 2)) == "no error");
  CHECK(parse_error(npy_bytes(kGood, payload, 3)) == "no error");
  const std::string scalar = npy_bytes("{'descr': '<f8', 'fortran_order': False, 'shape': ()}", std::string(8, '\0'));
  const NpyArray a = parse_npy(reinterpret_cast<const std::uint8_t*>(scalar.data()), scalar.size(), "s");
  CHECK(a.shape.empty());
  CHECK(a.data.size() == 1);
}

TEST_CASE("npy: malformed files are refused with a message naming file and problem", "[data]") {
  const std::string payload = floats(6);
  const auto with = [&](const std::string& dict) { return parse_error(npy_bytes(dict, payload)); };
  using Catch::Matchers::Contains;

  CHECK_THAT(parse_error("\x93NUMPZ\x01\x00"), Contains("mem.npy") && Contains("bad magic"));
  CHECK_THAT(parse_error("PK"), Contains("bad magic"));
  std::string v4 = npy_bytes(kGood, payload);
  v4[6] = 4;
  CHECK_THAT(parse_error(v4), Contains("unsupported format version 4.0"));
  CHECK_THAT(parse_error(npy_bytes(kGood, payload).substr(0, 9)), Contains("truncated header length"));
  CHECK_THAT(parse_error(npy_bytes(kGood, payload).substr(0, 40)), Contains("truncated header"));

  CHECK_THAT(with("['descr', '<f4']"), Contains("not a Python dict"));
  CHECK_THAT(with("{'descr': '<f4', 'fortran_order': False}"), Contains("lacks the key 'shape'"));
  CHECK_THAT(with("{'descr': '<f4', 'shape': (2, 3)}"), Contains("lacks the key 'fortran_order'"));
  CHECK_THAT(with("{'fortran_order': False, 'shape': (2, 3)}"), Contains("lacks the key 'descr'"));
  CHECK_THAT(with("{'descr': '<f4', 'descr': '<f4', 'fortran_order': False, 'shape': (2, 3)}"), Contains("duplicate key"));
  CHECK_THAT(with("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), 'x': 1}"), Contains("unexpected header key 'x'"));
  CHECK_THAT(with("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3) 'a'}"), Contains("expected ',' or '}'"));
  CHECK_THAT(with(kGood + " junk"), Contains("after the closing '}'"));
  CHECK_THAT(parse_error(npy_bytes(kGood, payload).replace(10 + kGood.size(), 1, " ")), Contains("newline"));

  CHECK_THAT(with("{'descr': '|u1', 'fortran_order': False, 'shape': (2, 3), }"), Contains("unsupported dtype '|u1'"));
  CHECK_THAT(with("{'descr': '<i4', 'fortran_order': False, 'shape': (2, 3), }"), Contains("unsupported dtype"));
  CHECK_THAT(with("{'descr': '>f4', 'fortran_order': False, 'shape': (2, 3), }"), Contains("big-endian"));
  CHECK_THAT(with("{'descr': '<f4', 'fortran_order': True, 'shape': (2, 3), }"), Contains("fortran_order True"));
  CHECK_THAT(with("{'descr': '<f4', 'fortran_order': 0, 'shape': (2, 3), }"), Contains("True or False"));

  CHECK_THAT(with("{'descr': '<f4', 'fortran_order': False, 'shape': [2, 3], }"), Contains("must be a tuple"));
  CHECK_THAT(with("{'descr': '<f4', 'fortran_order': False, 'shape': (2, -3), }"), Contains("non-negative integer"));
  CHECK_THAT(with("{'descr': '<f4', 'fortran_order': False, 'shape': (2 3), }"), Contains("expected ',' or ')'"));
  CHECK_THAT(with("{'descr': '<f4', 'fortran_order': False, 'shape': (6), }"), Contains("not a tuple"));
  CHECK_THAT(with("{'descr': '<f4', 'fortran_order': False, 'shape': (2.5, 3), }"), Contains("shape"));
  CHECK_THAT(with("{'descr': '<f4', 'fortran_order': False, 'shape': (99999999999999999999, 1), }"), Contains("too large"));
  CHECK_THAT(with("{'descr': '<f4', 'fortran_order': False, 'shape': (65536, 65536), }"), Contains("more than 2^31"));

  CHECK_THAT(parse_error(npy_bytes(kGood, floats(5))), Contains("truncated data"));
  CHECK_THAT(parse_error(npy_bytes("{'descr': '<f4', 'fortran_order': False, 'shape': (1000000, 68, 2), }", payload)),
             Contains("truncated data"));
  CHECK_THAT(parse_error(npy_bytes(kGood, floats(6) + "x")), Contains("trailing garbage: 1 bytes"));
}

TEST_CASE("npy: a missing file and a failed write name the path", "[data]") {
  using Catch::Matchers::Contains;
  CHECK_THROWS_WITH(read_npy("/nonexistent/x.npy"), Contains("/nonexistent/x.npy"));
  const float x = 1;
  CHECK_THROWS_WITH(write_npy("/nonexistent/dir/y.npy", {1}, &x), Contains("/nonexistent/dir/y.npy"));
}
