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
