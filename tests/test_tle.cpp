// TLE reader. Format: Kelso, CelesTrak "Frequently asked questions: two-line element set format".
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "kessler/astro/tle.hpp"
#include "test_paths.hpp"

using namespace kessler::astro;

namespace {
// ISS (ZARYA), the example record of the CelesTrak FAQ / Vallado's SGP4 test set.
const char* kIss1 = "1 25544U 98067A   08264.51782528 -.00002182  00000-0 -11606-4 0  2927";
const char* kIss2 = "2 25544  51.6416 247.4627 0006703 130.5360 325.0288 15.72125391563537";

std::string expect_error(const std::string& text) {
  try {
    (void)parse_tle(text, "test.tle");
  } catch (const TleError& e) { return e.what(); }
  ADD_FAILURE() << "no error for:\n" << text;
  return "";
}
}  // namespace

TEST(Tle, IssRecordFields) {
  const auto r = parse_tle(std::string("ISS (ZARYA)\n") + kIss1 + "\n" + kIss2 + "\n");
  ASSERT_EQ(r.records.size(), 1u);
  const Tle& t = r.records[0];
  EXPECT_EQ(t.name, "ISS (ZARYA)");
  EXPECT_EQ(t.norad_id, 25544);
  EXPECT_EQ(t.intl_designator, "98067A");
  EXPECT_NEAR(t.elements.i / DEG, 51.6416, 1e-10);
  EXPECT_NEAR(t.elements.raan / DEG, 247.4627, 1e-10);
  EXPECT_NEAR(t.elements.e, 0.0006703, 1e-12);
  EXPECT_NEAR(t.elements.argp / DEG, 130.5360, 1e-10);
  EXPECT_NEAR(t.elements.mean_anomaly / DEG, 325.0288, 1e-10);
  EXPECT_NEAR(t.bstar, -0.11606e-4, 1e-12);
  // a = (mu / n^2)^(1/3), n = 15.72125391 rev/day.
  const double n = 15.72125391 * TWO_PI / 86400.0;
  EXPECT_NEAR(t.elements.a, std::cbrt(MU_EARTH / (n * n)), 1e-9);
  // Epoch 2008 day 264.51782528 = 2008-09-20 12:25:40.104 UTC; JD 2454730.01782528 (Vallado).
  EXPECT_NEAR(t.epoch_jd, 2454730.01782528, 1e-8);
  EXPECT_EQ(t.epoch_iso, "2008-09-20T12:25:40.104Z");
}

TEST(Tle, JulianDateValladoExample3_4) {
  // Vallado Example 3-4: 1996 Oct 26, 14:20:00 UTC -> JD 2450383.09722222.
  EXPECT_NEAR(julian_date(1996, 10, 26, 14, 20, 0.0), 2450383.09722222, 1e-8);
  EXPECT_EQ(jd_to_iso(2450383.09722222), "1996-10-26T14:20:00.000Z");
}

TEST(Tle, TwoLineAndCrlf) {
  const auto r = parse_tle(std::string(kIss1) + "\r\n" + kIss2 + "\r\n");
  ASSERT_EQ(r.records.size(), 1u);
  EXPECT_EQ(r.records[0].name, "NORAD 25544");
}

TEST(Tle, AllIridiumRecordsLoad) {
  const auto r = load_tle(kessler_test::data_path("iridium33_debris_2021-10.tle"));
  EXPECT_EQ(r.records.size(), 332u);
  EXPECT_EQ(r.skipped, 0);
  EXPECT_EQ(r.records[0].norad_id, 24946);
  for (const auto& t : r.records) {
    EXPECT_GT(t.elements.a, 6378.137 + 200);
    EXPECT_LT(t.elements.e, 0.1);
  }
  const auto c = load_tle(kessler_test::data_path("cosmos2251_debris_2021-10.tle"));
  EXPECT_EQ(c.records.size(), 1048u);
}

TEST(Tle, WrongChecksumNamesLine) {
  std::string bad = kIss2;
  bad[68] = bad[68] == '7' ? '8' : '7';
  const std::string msg = expect_error(std::string("ISS\n") + kIss1 + "\n" + bad + "\n");
  EXPECT_NE(msg.find("test.tle:3:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("checksum"), std::string::npos) << msg;
}

TEST(Tle, TruncatedLineNamesLine) {
  const std::string msg =
      expect_error(std::string("ISS\n") + std::string(kIss1).substr(0, 50) + "\n" + kIss2 + "\n");
  EXPECT_NE(msg.find("test.tle:2:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("truncated"), std::string::npos) << msg;
}

TEST(Tle, SwappedLineOrderNamesLine) {
  const std::string msg = expect_error(std::string("ISS\n") + kIss2 + "\n" + kIss1 + "\n");
  EXPECT_NE(msg.find("test.tle:2:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("line order"), std::string::npos) << msg;
}

TEST(Tle, UnknownEpochFormatNamesLine) {
  std::string l1 = kIss1;
  l1.replace(18, 14, "2008-09-20T12:");  // not YYDDD.DDDDDDDD
  l1[68] = static_cast<char>('0' + tle_checksum(l1));
  const std::string msg = expect_error(std::string("ISS\n") + l1 + "\n" + kIss2 + "\n");
  EXPECT_NE(msg.find("test.tle:2:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("epoch"), std::string::npos) << msg;
}

TEST(Tle, FieldRangeAndSkipInvalid) {
  std::string l2 = kIss2;
  l2.replace(8, 8, "191.6416");  // inclination > 180
  l2[68] = static_cast<char>('0' + tle_checksum(l2));
  const std::string text = std::string("BAD\n") + kIss1 + "\n" + l2 + "\nISS\n" + kIss1 + "\n" + kIss2 + "\n";
  const std::string msg = expect_error(text);
  EXPECT_NE(msg.find("inclination"), std::string::npos) << msg;
  const auto r = parse_tle(text, "test.tle", true);
  EXPECT_EQ(r.records.size(), 1u);
  EXPECT_EQ(r.skipped, 1);
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_NE(r.errors[0].find("test.tle:3:"), std::string::npos);
}

TEST(Tle, MissingFileNamesPath) {
  try {
    (void)load_tle("/nonexistent/x.tle");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/x.tle"), std::string::npos);
  }
}

// A B* field whose exponent is a lone sign ("12345-") names the field and line (it used to reach a
// bare std::stod).
TEST(Tle, LoneExponentSignNamesFieldAndLine) {
  std::string l1 = kIss1;
  l1.replace(53, 8, "-116060-");
  l1[68] = static_cast<char>('0' + tle_checksum(l1));
  const std::string msg = expect_error(std::string("ISS\n") + l1 + "\n" + kIss2 + "\n");
  EXPECT_NE(msg.find("test.tle:2:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("B*"), std::string::npos) << msg;
}

// Physically impossible orbits are refused: at 17.5 rev/day the semi-major axis (6,268 km) is
// inside the Earth; with e = 0.06 the ISS's perigee (6,321 km) is.
TEST(Tle, PerigeeBelowTheSurfaceIsRefused) {
  for (const auto& [col, len, value] : {std::tuple<int, int, const char*>{52, 11, "17.50000000"},
                                        std::tuple<int, int, const char*>{26, 7, "0600000"}}) {
    std::string l2 = kIss2;
    l2.replace(col, len, value);
    l2[68] = static_cast<char>('0' + tle_checksum(l2));
    const std::string msg = expect_error(std::string("ISS\n") + kIss1 + "\n" + l2 + "\n");
    EXPECT_NE(msg.find("test.tle:3:"), std::string::npos) << msg;
    EXPECT_NE(msg.find("perigee"), std::string::npos) << msg;
  }
}
