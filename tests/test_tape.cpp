// The tape and the arena: ordering, scopes, no_grad, memory reuse.
#include <catch2/catch.hpp>

#include "autograd/params.hpp"
#include "autograd/tape.hpp"

using namespace suhmo;
using namespace suhmo::ad;

TEST_CASE("arena reuses its blocks after recover_all", "[arena]") {
  Arena a;
  for (int step = 0; step < 3; ++step) {
    for (int i = 0; i < 100; ++i) {
      void* p = a.allocate(10000);
      REQUIRE(reinterpret_cast<std::uintptr_t>(p) % Arena::kAlignment == 0);
    }
    a.recover_all();
  }
  std::size_t blocks = a.block_allocations();
  for (int i = 0; i < 100; ++i) a.allocate(10000);
  a.recover_all();
  REQUIRE(a.block_allocations() == blocks);
}

TEST_CASE("arena rewind frees only what came after the mark", "[arena]") {
  Arena a;
  a.allocate(100);
  Arena::Mark m = a.mark();
  std::size_t used = a.bytes_in_use();
  a.allocate(1 << 20);
  REQUIRE(a.bytes_in_use() > used);
  a.rewind(m);
  REQUIRE(a.bytes_in_use() == used);
}

TEST_CASE("no_grad records nothing and detach stops gradients", "[tape]") {
  tape().clear();
  Var x = tape().variable(Mat::Ones(2, 2));
  REQUIRE(x.requires_grad());
  {
    NoGrad ng;
    Var y = tape().variable(Mat::Ones(2, 2));
    REQUIRE_FALSE(y.requires_grad());
  }
  REQUIRE_FALSE(detach(x).requires_grad());
  REQUIRE(tape().num_nodes() == 0);  // leaves are not recorded
  tape().clear();
}

TEST_CASE("parameters are contiguous and their leaves alias the store", "[params]") {
  ParamStore store;
  Parameter a = store.add("a", 2, 3);
  Parameter b = store.add("b", 1, 4);
  // Each parameter starts on a 64-byte boundary (see ParamStore), right after the previous one.
  const std::size_t align = 64 / sizeof(Real);
  REQUIRE(b.info().offset == (6 + align - 1) / align * align);
  REQUIRE(store.size() == b.info().offset + 4);
  REQUIRE(reinterpret_cast<std::uintptr_t>(b.value().data()) % 64 == 0);
  REQUIRE_THROWS_WITH(store.add("a", 1, 1), Catch::Contains("defined twice"));
  REQUIRE_THROWS_WITH(store.find("c"), Catch::Contains("'c'"));
  tape().clear();
  Var va = a.var();
  REQUIRE(va.val().data() == store.values());
  REQUIRE(va.grad().data() == store.grads());
  store.set_requires_grad(false);
  REQUIRE_FALSE(a.var().requires_grad());
  tape().clear();
}
