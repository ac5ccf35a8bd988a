// runUnitsInParallel with shared JobSlots (experiments/unit_runner.h, experiments/study.h): two runs side by
// side hold no more units at once than there are slots, and without slots each run has its own `jobs`.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <thread>

#include "experiments/study.h"
#include "experiments/unit_runner.h"

namespace skillspace::experiments {
namespace {

// Two runs of 6 units with jobs = 2 each, side by side; returns the most units seen running at once.
int mostAtOnce(JobSlots* slots) {
  std::atomic<int> running{0}, most{0};
  auto work = [&](std::size_t) {
    const int now = ++running;
    int seen = most.load();
    while (now > seen && !most.compare_exchange_weak(seen, now)) {
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    --running;
  };
  std::thread a([&] { runUnitsInParallel(2, 6, work, slots); });
  std::thread b([&] { runUnitsInParallel(2, 6, work, slots); });
  a.join();
  b.join();
  return most.load();
}

TEST(JobSlots, TwoRunsSideBySideHoldNoMoreUnitsThanTheSlots) {
  JobSlots two(2);
  EXPECT_LE(mostAtOnce(&two), 2);
  JobSlots one(1);
  EXPECT_EQ(mostAtOnce(&one), 1);
  EXPECT_GT(mostAtOnce(nullptr), 2);  // without slots: up to 2 + 2
}

TEST(JobSlots, EveryUnitRunsOnceAndAnErrorStillReleasesItsSlot) {
  JobSlots one(1);
  std::atomic<int> calls{0};
  EXPECT_THROW(runUnitsInParallel(2, 4, [&](std::size_t i) {
                 ++calls;
                 if (i == 0) throw std::runtime_error("unit 0 failed");
               }, &one),
               std::runtime_error);
  // the failed unit's slot came back: another run can take it
  std::atomic<int> done{0};
  runUnitsInParallel(2, 5, [&](std::size_t) { ++done; }, &one);
  EXPECT_EQ(done.load(), 5);
  EXPECT_GE(calls.load(), 1);
}

}  // namespace
}  // namespace skillspace::experiments
