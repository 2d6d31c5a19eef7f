// `point --compare`'s comparison of a material curve with a DEM curve, on hand-made curves whose
// errors are known row by row.
#include <catch2/catch.hpp>
#include <cmath>
#include <string>
#include <vector>

#include "nanopress/constitutive/curve_compare.hpp"

using namespace nanopress::constitutive;

namespace {

/// A loading-only DEM table p_z = 2e-4 exp(20 (rho - 0.3)) GPa on rho = 0.305, 0.315, ... 0.585
/// (inside the bands, away from their edges) with SEM 1 % of p_z (the other stresses equal p_z:
/// compare_curves needs their columns).
CurveTable dem_table() {
  CurveTable t;
  for (const std::string c : {"phase", "density", "p_z", "p_z_sem", "p_x", "p_y", "p", "tau"}) t.values[c];
  for (int i = 0; i < 29; ++i) {
    const double rho = 0.305 + 0.01 * i, pz = 2e-4 * std::exp(20.0 * (rho - 0.3));
    t.values["phase"].push_back(0.0);
    t.values["density"].push_back(rho);
    t.values["p_z"].push_back(pz);
    t.values["p_z_sem"].push_back(0.01 * pz);
    for (const std::string c : {"p_x", "p_y", "p", "tau"}) t.values[c].push_back(pz);
  }
  return t;
}

}  // namespace

TEST_CASE("curve comparison: the loading p_z by density band counts each row once, with its relative error",
          "[compare]") {
  const CurveTable dem = dem_table();
  // the model: the DEM's own curve, 1 % high below rho = 0.40 (within 2 SEM), 5 % high from 0.40
  // to 0.45 (outside), exact above; on a fine density grid so the interpolation is exact to 1e-6
  std::vector<PointRow> model;
  for (int i = 0; i <= 3200; ++i) {
    PointRow r;
    r.density = 0.30 + 1e-4 * i;
    const double factor = r.density < 0.40 - 1e-12 ? 1.01 : (r.density < 0.45 - 1e-12 ? 1.05 : 1.0);
    r.p_z = factor * 2e-4 * std::exp(20.0 * (r.density - 0.3));
    r.p_x = r.p_y = r.p = r.tau = r.p_z;
    model.push_back(r);
  }
  const CurveComparison c = compare_curves(dem, model);
  REQUIRE(c.load_pz_bands.size() == 6);  // 0.30-0.35 ... 0.55-0.60
  std::size_t rows = 0, inside = 0;
  for (const DensityBand& b : c.load_pz_bands) {
    INFO("band " << b.lo << "-" << b.hi);
    CHECK(b.hi - b.lo == Approx(CurveComparison::band_width));
    rows += b.points;
    inside += b.within_2sem;
  }
  CHECK(rows == 29);
  // the bands add up to the "load p_z" line's share
  const QuantityError* pz = nullptr;
  for (const QuantityError& e : c.errors)
    if (e.phase == 0 && e.name == "p_z") pz = &e;
  REQUIRE(pz != nullptr);
  CHECK(pz->points == rows);
  CHECK(pz->within_2sem == Approx(double(inside) / double(rows)));
  // 0.305 ... 0.345 +1 % but p_z < 1 MPa (no relative error), 0.355 ... 0.395 +1 % (0.385 and
  // 0.395 at p_z >= 1 MPa), 0.405 ... 0.445 +5 %, 0.455 ... exact
  const DensityBand &b0 = c.load_pz_bands[0], &b1 = c.load_pz_bands[1], &b2 = c.load_pz_bands[2],
                    &b3 = c.load_pz_bands[3];
  CHECK(b0.lo == Approx(0.30));
  CHECK(b0.points == 5);
  CHECK(b0.within_2sem == 5);
  CHECK(std::isnan(b0.mean_relative));
  CHECK(b1.points == 5);
  CHECK(b1.within_2sem == 5);
  CHECK(b1.mean_relative == Approx(0.01).margin(1e-5));
  CHECK(b2.points == 5);
  CHECK(b2.within_2sem == 0);
  CHECK(b2.mean_relative == Approx(0.05).margin(1e-5));
  CHECK(b3.within_2sem == b3.points);
  CHECK(std::fabs(b3.mean_relative) < 1e-5);
}

TEST_CASE("Student's t share within 2: the closed forms and a quadrature of the density", "[compare]") {
  constexpr double pi = 3.14159265358979323846;
  // hand values: dof 1 (Cauchy) 2/pi atan 2; dof 2 x / sqrt(2 + x^2); dof 3 2/pi (theta + sin cos),
  // theta = atan(2 / sqrt 3)
  CHECK(student_t_within(2.0, 1) == Approx(2.0 / pi * std::atan(2.0)).epsilon(1e-12));
  CHECK(student_t_within(2.0, 2) == Approx(2.0 / std::sqrt(6.0)).epsilon(1e-12));
  CHECK(student_t_within(2.0, 3) == Approx(0.8606738).epsilon(1e-6));
  CHECK(student_t_within(2.0, 5) == Approx(0.8980605).epsilon(1e-6));  // 6 realizations, data/dem
  // towards the normal distribution's 0.9544997 (dof 1000: 0.95422)
  CHECK(student_t_within(2.0, 1000) == Approx(0.95422).epsilon(2e-5));
  CHECK(student_t_within(-2.0, 4) == student_t_within(2.0, 4));
  CHECK_THROWS(student_t_within(2.0, 0));
  // every dof up to 40, at several x, against Simpson's rule on the density
  for (int dof = 1; dof <= 40; ++dof)
    for (const double x : {0.5, 1.0, 2.0, 3.0}) {
      const double c = std::exp(std::lgamma(0.5 * (dof + 1)) - std::lgamma(0.5 * dof)) / std::sqrt(dof * pi);
      const int n = 2000;
      double sum = 0;
      for (int i = 0; i <= n; ++i) {
        const double t = x * i / n, w = (i == 0 || i == n) ? 1 : (i % 2 ? 4 : 2);
        sum += w * c * std::pow(1.0 + t * t / dof, -0.5 * (dof + 1));
      }
      INFO("dof " << dof << ", x " << x);
      CHECK(student_t_within(x, dof) == Approx(2.0 * sum * x / (3.0 * n)).epsilon(1e-9));
    }
}

TEST_CASE("curve comparison: the share an exact mean would meet follows the rows' realizations", "[compare]") {
  CurveTable dem = dem_table();
  // 14 rows averaged over 6 realizations (5 degrees of freedom), 15 over 4 (3)
  for (int i = 0; i < 29; ++i) dem.values["realizations"].push_back(i < 14 ? 6.0 : 4.0);
  std::vector<PointRow> model;
  for (int i = 0; i <= 3200; ++i) {
    PointRow r;
    r.density = 0.30 + 1e-4 * i;
    r.p_z = r.p_x = r.p_y = r.p = r.tau = 2e-4 * std::exp(20.0 * (r.density - 0.3));
    model.push_back(r);
  }
  const CurveComparison c = compare_curves(dem, model);
  const QuantityError* pz = nullptr;
  for (const QuantityError& e : c.errors)
    if (e.phase == 0 && e.name == "p_z") pz = &e;
  REQUIRE(pz != nullptr);
  CHECK(pz->within_2sem == Approx(1.0));
  CHECK(pz->within_2sem_exact_mean == Approx((14 * 0.8980605 + 15 * 0.8606738) / 29).epsilon(1e-6));
  // without the column (a single run, or an older data set): unknown
  dem.values.erase("realizations");
  for (const QuantityError& e : compare_curves(dem, model).errors) CHECK(e.within_2sem_exact_mean == -1);
}
