// reports/progress.h: the line at every 10 % in a log, the first line after a few seconds, and the warning
// when the ETA passes a day.
#include "reports/progress.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <sstream>
#include <thread>

using skillspace::reports::Progress;

namespace {
int lines(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }
}  // namespace

TEST(Progress, ALogGetsALineAtEveryTenPercentAndNothingWhenQuiet) {
  std::ostringstream out, quiet;
  {
    Progress p("study", 100, false, out, /*tty=*/0);
    Progress q("study", 100, true, quiet, 0);
    for (int i = 0; i < 100; ++i) {
      p.advance();
      q.advance();
    }
  }
  EXPECT_EQ(lines(out.str()), 10) << out.str();
  EXPECT_NE(out.str().find("study: 100 % (100/100)"), std::string::npos) << out.str();
  EXPECT_EQ(out.str().find("warning"), std::string::npos);
  EXPECT_TRUE(quiet.str().empty());
}

TEST(Progress, AFirstLineComesAfterAFewSecondsAndASlowRunIsWarnedOnce) {
  std::ostringstream out;
  Progress p("slow", 1000000, false, out, /*tty=*/0);
  p.set(1);
  EXPECT_TRUE(out.str().empty()) << "nothing before kFirstLineSeconds";
  std::this_thread::sleep_for(std::chrono::duration<double>(Progress::kFirstLineSeconds + 0.1));
  p.set(2);  // 2 of 10^6 steps in ~3 s: the rest takes ~18 days
  const std::string s = out.str();
  EXPECT_NE(s.find("slow:   0 % (2/1000000)"), std::string::npos) << s;
  EXPECT_NE(s.find("slow: warning: at the speed so far the rest takes"), std::string::npos) << s;
  EXPECT_EQ(lines(s), 2) << s;
  p.set(3);
  EXPECT_EQ(out.str(), s) << "one first line and one warning, not one per call";
}
