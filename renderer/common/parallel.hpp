#pragma once
// Runs fn(i) for i in [0, count) on every core, item i on worker i % workers: the result may
// not depend on which worker ran what (each item writes only its own outputs).
#include <algorithm>
#include <thread>
#include <vector>

namespace cumulus {

template <class Fn>
void parallelFor(int count, Fn fn) {
  const int workers = std::max(1, std::min(int(std::thread::hardware_concurrency()), count));
  std::vector<std::thread> threads;
  for (int w = 0; w < workers; ++w)
    threads.emplace_back([&, w] {
      for (int i = w; i < count; i += workers) fn(i);
    });
  for (auto& t : threads) t.join();
}

}  // namespace cumulus
