#include "io/svg_plot.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace tessera {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

int CountOf(const std::string& text, const std::string& what) {
  int n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

TEST(NiceTicksTest, ATwentySecondAxisGoesInFives) {
  // Steps 1 and 2 would need 21 and 11 ticks (> 8); 5 needs 5.
  EXPECT_EQ(NiceTicks(0.0, 20.0, 8), (std::vector<double>{0, 5, 10, 15, 20}));
}

TEST(NiceTicksTest, ARangeAcrossZeroHasAnExactZeroTick) {
  // Step 0.005 would need -0.015..0.025, 9 ticks; 0.01 needs -0.02..0.03, 6.
  const std::vector<double> t = NiceTicks(-0.013, 0.021, 8);
  ASSERT_EQ(t.size(), 6u);
  EXPECT_DOUBLE_EQ(t.front(), -0.02);
  EXPECT_DOUBLE_EQ(t.back(), 0.03);
  EXPECT_EQ(t[2], 0.0);
  EXPECT_FALSE(std::signbit(t[2]));
}

TEST(NiceTicksTest, ASinglePointIsWidened) {
  // lo = hi = 3 widens by max(3 / 10, 1) = 1 to [2, 4]; step 0.2 needs 11
  // ticks, 0.5 needs 5.
  EXPECT_EQ(NiceTicks(3.0, 3.0, 8), (std::vector<double>{2, 2.5, 3, 3.5, 4}));
}

// Over random ranges: the ticks cover the range at a 1-2-5 step with at
// most max_ticks of them, and the next smaller 1-2-5 step would need more.
TEST(NiceTicksTest, CoverTheRangeWithTheSmallestStepThatFits) {
  std::mt19937_64 rng(29);  // seeded: the same ranges every run
  std::uniform_real_distribution<double> exponent(-6.0, 6.0), unit(-1.0, 1.0);
  auto count = [](double lo, double hi, double step) {
    return std::llround(std::ceil(hi / step) - std::floor(lo / step)) + 1;
  };
  for (int trial = 0; trial < 2000; ++trial) {
    const double scale = std::pow(10.0, exponent(rng));
    double lo = unit(rng) * scale, hi = unit(rng) * scale;
    if (hi < lo) std::swap(lo, hi);
    if (hi == lo) continue;
    const int max_ticks = 3 + trial % 8;
    const std::vector<double> t = NiceTicks(lo, hi, max_ticks);
    ASSERT_GE(t.size(), 2u);
    ASSERT_LE(static_cast<int>(t.size()), max_ticks);
    const double step = t[1] - t[0];
    EXPECT_LE(t.front(), lo + 1e-12 * scale);
    EXPECT_GE(t.back(), hi - 1e-12 * scale);
    const double mantissa = step / std::pow(10.0, std::floor(std::log10(step) + 1e-9));
    EXPECT_TRUE(std::abs(mantissa - 1) < 1e-6 || std::abs(mantissa - 2) < 1e-6 ||
                std::abs(mantissa - 5) < 1e-6)
        << step;
    // The next smaller 1-2-5 step: 5 -> 2, 2 -> 1, 1 -> 0.5.
    const double smaller = std::abs(mantissa - 1) < 1e-6 ? step / 2 : (std::abs(mantissa - 2) < 1e-6 ? step / 2 : step * 0.4);
    EXPECT_GT(count(lo, hi, smaller), max_ticks) << lo << " " << hi << " " << step;
  }
}

TEST(NiceTicksTest, RejectsBadRanges) {
  EXPECT_THROW(NiceTicks(1.0, 0.0, 8), std::invalid_argument);
  EXPECT_THROW(NiceTicks(kNan, 1.0, 8), std::invalid_argument);
  EXPECT_THROW(NiceTicks(0.0, 1.0, 1), std::invalid_argument);
}

TEST(LogTicksTest, DecadesCoverTheRange) {
  // A fit's costs, 0.0075 to 145 mm^2: 10^-3 to 10^3, 7 ticks (<= 8).
  const std::vector<double> t = LogTicks(0.0075, 145.0, 8);
  ASSERT_EQ(t.size(), 7u);
  EXPECT_DOUBLE_EQ(t.front(), 1e-3);
  EXPECT_DOUBLE_EQ(t.back(), 1e3);
  EXPECT_EQ(LogTicks(2.0, 3.0, 8), (std::vector<double>{1, 10}));
  EXPECT_THROW(LogTicks(0.0, 1.0, 8), std::invalid_argument);
  EXPECT_THROW(LogTicks(1.0, 10.0, 1), std::invalid_argument);
}

TEST(LogTicksTest, WideRangesLabelEveryFewDecades) {
  // 1e-25 to 664.8 spans decades -25..3, 29 of them: stride 4 (multiples
  // of 4 from -28 to 4: 9 ticks) is too many for 8; stride 5 (-25..5: 7)
  // fits.
  const std::vector<double> t = LogTicks(1e-25, 664.8, 8);
  ASSERT_EQ(t.size(), 7u);
  EXPECT_DOUBLE_EQ(t.front(), 1e-25);
  EXPECT_DOUBLE_EQ(t[1], 1e-20);
  EXPECT_DOUBLE_EQ(t.back(), 1e5);
}

TEST(FormatTicksTest, OneFormatPerAxisWithTheStepsDecimals) {
  EXPECT_EQ(FormatTicks({0, 5, 10, 15}, false), (std::vector<std::string>{"0", "5", "10", "15"}));
  EXPECT_EQ(FormatTicks({0, 0.25, 0.5}, false), (std::vector<std::string>{"0.00", "0.25", "0.50"}));
  EXPECT_EQ(FormatTicks({-0.02, -0.01, 0, 0.01}, false),
            (std::vector<std::string>{"-0.02", "-0.01", "0.00", "0.01"}));
  // Large ticks keep fixed notation below 1e7: no mix of forms on one axis.
  EXPECT_EQ(FormatTicks({99000, 99500, 100000, 100500}, false),
            (std::vector<std::string>{"99000", "99500", "100000", "100500"}));
  // Exponent notation with the digits that tell the step's ticks apart.
  EXPECT_EQ(FormatTicks({1.0001e-4, 1.0002e-4}, false),
            (std::vector<std::string>{"1.0001e-04", "1.0002e-04"}));
  EXPECT_EQ(FormatTicks({0, 2e8, 4e8}, false), (std::vector<std::string>{"0", "2e+08", "4e+08"}));
  EXPECT_EQ(FormatTicks({1e-3, 1, 1e6}, true), (std::vector<std::string>{"0.001", "1", "1e+06"}));
}

TEST(DecimateMinMaxTest, KeepsEachColumnsExtremesInOrder) {
  // 20000 samples of a noisy sine into 100 columns: at most 200 points,
  // each an input point, x ascending, and the global extremes kept exactly.
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 0.05);
  std::vector<double> x(20000), y(20000);
  for (size_t i = 0; i < x.size(); ++i) {
    x[i] = 0.001 * i;
    y[i] = std::sin(x[i]) + noise(rng);
  }
  std::vector<double> xo, yo;
  DecimateMinMax(x, y, 100, &xo, &yo);
  ASSERT_EQ(xo.size(), yo.size());
  EXPECT_LE(xo.size(), 200u);
  EXPECT_GE(xo.size(), 150u);
  EXPECT_TRUE(std::is_sorted(xo.begin(), xo.end()));
  for (size_t i = 0; i < xo.size(); ++i) {
    const size_t k = static_cast<size_t>(std::llround(xo[i] / 0.001));
    ASSERT_LT(k, y.size());
    EXPECT_EQ(yo[i], y[k]);
  }
  EXPECT_EQ(*std::max_element(yo.begin(), yo.end()), *std::max_element(y.begin(), y.end()));
  EXPECT_EQ(*std::min_element(yo.begin(), yo.end()), *std::min_element(y.begin(), y.end()));
}

TEST(DecimateMinMaxTest, ARunOfNonFinitePointsIsOneGap) {
  std::vector<double> x(1000), y(1000);
  for (size_t i = 0; i < x.size(); ++i) {
    x[i] = i;
    y[i] = (i >= 400 && i < 450) ? kNan : 1.0 * i;
  }
  std::vector<double> xo, yo;
  DecimateMinMax(x, y, 20, &xo, &yo);
  EXPECT_EQ(std::count_if(yo.begin(), yo.end(), [](double v) { return std::isnan(v); }), 1);
  // Few points come back unchanged.
  DecimateMinMax({0, 1, 2}, {3, kNan, 5}, 20, &xo, &yo);
  EXPECT_EQ(xo, (std::vector<double>{0, 1, 2}));
  EXPECT_EQ(yo[0], 3);
  EXPECT_TRUE(std::isnan(yo[1]));
}

TEST(DecimateMinMaxTest, ManyGapsStayWithinSixPointsPerBucket) {
  // Every other point missing: 10000 points into 10 buckets come back as at
  // most 6 per bucket (extremes before and after the first gap, the gaps).
  std::vector<double> x(10000), y(10000);
  for (size_t i = 0; i < x.size(); ++i) {
    x[i] = i;
    y[i] = i % 2 ? kNan : std::sin(0.01 * i);
  }
  std::vector<double> xo, yo;
  DecimateMinMax(x, y, 10, &xo, &yo);
  EXPECT_LE(xo.size(), 60u);
  EXPECT_GT(xo.size(), 10u);
  for (size_t i = 1; i < yo.size(); ++i)
    EXPECT_FALSE(std::isnan(yo[i]) && std::isnan(yo[i - 1])) << "two gaps in a row at " << i;
}

TEST(PlotToSvgTest, MapsDataToPixelsLinearly) {
  // Default layout: the plot spans x 74..744 px and y 30..236 px (panel
  // height 280 minus the bottom margin 44). The data's range [0, 10] x
  // [0, 1] is already on ticks (steps 2 and 0.2), so (0, 0) is the
  // bottom-left corner and (10, 1) the top-right one, and (5, 0.5) is
  // their midpoint (409, 133).
  PlotPanel p;
  p.series.push_back({"line", {0.0, 5.0, 10.0}, {0.0, 0.5, 1.0}});
  const std::string svg = PlotToSvg({p});
  EXPECT_NE(svg.find("d=\"M74.00 236.00 L409.00 133.00 L744.00 30.00\""), std::string::npos) << svg;
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
}

TEST(PlotToSvgTest, ALogAxisMapsDecadesEvenly) {
  // Costs 0.01 and 100 on ticks 10^-2..10^2: 0.01 at the bottom (236), 1
  // halfway (133), 100 at the top (30).
  PlotPanel p;
  p.log_y = true;
  p.series.push_back({"cost", {0.0, 1.0, 2.0}, {0.01, 1.0, 100.0}});
  const std::string svg = PlotToSvg({p});
  EXPECT_NE(svg.find("M74.00 236.00 L409.00 133.00 L744.00 30.00"), std::string::npos) << svg;
}

TEST(PlotToSvgTest, GapsBreakTheLineAndNoNonFiniteNumberIsWritten) {
  PlotPanel p;
  p.series.push_back({"a", {0, 1, 2, 3, 4}, {1, 2, kNan, 4, 5}});
  PlotPanel q;
  q.log_y = true;  // 0 and a negative value cannot be drawn on a log axis
  q.series.push_back({"b", {0, 1, 2, 3}, {1, 0, -1, 10}});
  const std::string svg = PlotToSvg({p, q});
  EXPECT_EQ(CountOf(svg, "d=\"M"), 2);
  EXPECT_EQ(CountOf(svg, " M"), 2);  // each path has a second subpath
  for (const char* bad : {"nan", "inf", "NaN"}) EXPECT_EQ(svg.find(bad), std::string::npos) << bad;
}

TEST(PlotToSvgTest, ExtremeMagnitudesNeverWriteANonFiniteNumber) {
  // Ranges whose difference or outer tick would overflow, and a log axis
  // reaching below the smallest normal double: the points beyond
  // kMaxPlotMagnitude or below kMinLogValue are gaps, the rest is drawn.
  PlotPanel wide;
  wide.series.push_back({"a", {0, 1, 2, 3}, {-1e308, 1e308, 1e300, 1.7e308}});
  PlotPanel log;
  log.log_y = true;
  log.series.push_back({"b", {0, 1, 2}, {5e-324, 1.0, 1.5e308}});
  for (const PlotPanel& p : {wide, log}) {
    const std::string svg = PlotToSvg({p});
    for (const char* bad : {"nan", "inf", "NaN"}) EXPECT_EQ(svg.find(bad), std::string::npos) << bad << svg;
  }
}

TEST(PlotToSvgTest, ALongLegendWrapsInsideTheFigure) {
  // Ten starts: every legend entry's x stays within the figure.
  PlotPanel p;
  p.title = "a fit's cost over the simulations spent";
  for (int k = 1; k <= 10; ++k) p.series.push_back({"start " + std::to_string(k), {0, 1}, {1, 2}});
  const std::string svg = PlotToSvg({p});
  for (size_t at = svg.find("<text x=\""); at != std::string::npos; at = svg.find("<text x=\"", at + 1))
    EXPECT_GE(std::stod(svg.substr(at + 9)), 0.0) << svg.substr(at, 60);
  EXPECT_EQ(CountOf(svg, ">start "), 10);
}

TEST(EscapeXmlTest, ControlCharactersAndBrokenUtf8BecomeQuestionMarks) {
  EXPECT_EQ(EscapeXml("a\x01" "b\tc"), "a?b\tc");
  EXPECT_EQ(EscapeXml("caf\xc3\xa9"), "caf\xc3\xa9");  // valid UTF-8 stays
  EXPECT_EQ(EscapeXml("x\xff\xc3y"), "x??y");            // broken sequences do not
}

TEST(PlotToSvgTest, TextIsEscapedAndEmptyPanelsSaySo) {
  PlotPanel p;
  p.title = "K<theta> & \"T_z\"";
  p.series.push_back({"x<y", {}, {}});
  const std::string svg = PlotToSvg({p});
  EXPECT_NE(svg.find("K&lt;theta&gt; &amp; &quot;T_z&quot;"), std::string::npos);
  EXPECT_NE(svg.find("x&lt;y"), std::string::npos);
  EXPECT_NE(svg.find("no data"), std::string::npos);
  EXPECT_EQ(svg.find("<theta>"), std::string::npos);
}

TEST(PlotToSvgTest, RejectsMismatchedSeriesAndNoPanels) {
  PlotPanel p;
  p.series.push_back({"bad", {0, 1}, {0}});
  EXPECT_THROW(PlotToSvg({p}), std::invalid_argument);
  EXPECT_THROW(PlotToSvg({}), std::invalid_argument);
}

}  // namespace
}  // namespace tessera
