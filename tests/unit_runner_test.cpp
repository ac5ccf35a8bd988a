// runUnitsInParallel with shared JobSlots (experiments/unit_runner.h, experiments/study.h): two runs side by
// side hold no more units at once than there are slots, and without slots each run has its own `jobs`; a
// free slot goes to the waiter of the highest priority; the suite's priority (Study::unitCost) is the
// learner's work per unit.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>
#include <vector>

#include "agent/learner_budget.h"
#include "experiments/config_io.h"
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

// Holds the only slot, queues one waiter per priority (in the order given, each waiting before the next
// asks), then releases it; returns the waiters' indices in the order they got the slot.
std::vector<std::size_t> orderServed(const std::vector<double>& priorities) {
  JobSlots one(1);
  one.acquire();
  std::mutex m;
  std::vector<std::size_t> served;
  std::vector<std::thread> waiters;
  for (std::size_t k = 0; k < priorities.size(); ++k) {
    waiters.emplace_back([&, k] {
      one.acquire(priorities[k]);
      {
        std::lock_guard<std::mutex> lock(m);
        served.push_back(k);
      }
      one.release();
    });
    while (one.waiting() < k + 1) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  one.release();
  for (auto& t : waiters) t.join();
  return served;
}

TEST(JobSlots, AFreeSlotGoesToTheHighestPriorityThenToTheFirstToAsk) {
  EXPECT_EQ(orderServed({1, 3, 2}), (std::vector<std::size_t>{1, 2, 0}));
  EXPECT_EQ(orderServed({5, 7, 5, 7}), (std::vector<std::size_t>{1, 3, 0, 2}));
  EXPECT_EQ(orderServed({0, 0, 0}), (std::vector<std::size_t>{0, 1, 2}));  // without priorities: first come
}

TEST(JobSlots, TwoFreeSlotsServeTwoWaitersAtOnce) {
  JobSlots two(2);
  two.acquire();
  two.acquire();
  // each waiter, once it holds a slot, waits (up to 10 s) for the other to hold one too: served one at a time,
  // the first would give up waiting and neither would see both held
  std::atomic<int> holding{0}, saw_both{0};
  std::vector<std::thread> waiters;
  for (int k = 0; k < 2; ++k) {
    waiters.emplace_back([&] {
      two.acquire(1.0);
      ++holding;
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
      while (holding.load() < 2 && std::chrono::steady_clock::now() < deadline)
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      if (holding.load() == 2) ++saw_both;
      two.release();
    });
    while (two.waiting() < std::size_t(k + 1)) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  two.release();
  two.release();  // both slots free at once: neither waiter waits for the other
  for (auto& t : waiters) t.join();
  EXPECT_EQ(saw_both.load(), 2);
}

TEST(StudyUnitCost, IsTheLearnersUpdatesTimesItsColumnsAndRanksTheSuitesStudies) {
  auto cost = [](const std::string& name, const std::string& assignment) {
    auto study = makeStudy(name);
    toml::table table = parseToml(defaultConfigText(name), name);
    if (!assignment.empty()) applyOverride(table, assignment);
    study->configure(table);
    return study->unitCost();
  };
  const double dup = cost("duplicate-tasks", ""), mg = cost("multigoal", ""), tg = cost("two-goal", "");
  EXPECT_GT(mg, 0);
  EXPECT_GT(tg, 0);
  EXPECT_GT(dup, mg);  // its units are the suite's longest (RESULTS.md: 53-56 s against 35-46 s)
  // the trainer's schedule: replay_ratio × (steps − warm-up), none during the warm-up
  agent::LearnerConfig l;
  l.trainer.replay_ratio = 1.0;
  l.trainer.warmup_steps = 1000;
  EXPECT_EQ(agent::learnerUpdates(l, 30000), 29000);
  EXPECT_EQ(agent::learnerUpdates(l, 999), 0);
  l.trainer.replay_ratio = 0.5;
  EXPECT_EQ(agent::learnerUpdates(l, 40000), 19500);
  // twice the steps past the warm-up, twice the cost
  EXPECT_DOUBLE_EQ(cost("multigoal", "env_steps=79000") / mg, 2.0);  // 40,000 − 1,000 shipped
  EXPECT_DOUBLE_EQ(cost("multigoal", "learner.batch_size=64") / mg, 2.0);
}

}  // namespace
}  // namespace skillspace::experiments
