// Enveloping benchmark: a labelled n^3 box block inside an analytic box domain, every scheme.
// Prints counts, time, and the starting quality of the new hexes.
#include <chrono>
#include <cstdio>

#include "src/envelope.hpp"
#include "tests/support/envelope_domain.hpp"
#include "tests/support/grid_mesh.hpp"

int main(int argc, char** argv) {
  using namespace hf;
  std::printf("%6s %-22s %9s %9s %8s %8s %8s %9s %9s\n", "n", "scheme", "hexes", "nodes", "ms", "vol>0", "jac>0",
              "minSJ", "nonType0");
  const int sizes[] = {3, 10, 20, 40};
  const int count = argc > 1 ? std::atoi(argv[1]) : 4;
  for (int i = 0; i < count && i < 4; ++i) {
    const int n = sizes[i];
    HexMesh m = test::block_mesh(n, n, n, 1.0);
    const auto paths = test::label_prism_block(m, test::EnvelopePrismDomain::box(Vec3::Zero(), Vec3::Constant(n)));
    const auto domain = test::EnvelopePrismDomain::box(Vec3::Constant(-0.5), Vec3::Constant(n + 0.5));
    for (EnvelopeScheme s : {EnvelopeScheme::Mode1, EnvelopeScheme::DoubleMode2, EnvelopeScheme::DoubleNonIsomorphic}) {
      EnvelopeOptions o;
      o.scheme = s;
      if (argc > 2) o.slit_offset_fraction = std::atof(argv[2]);
      if (argc > 3) o.first_layer_fraction = std::atof(argv[3]);
      const auto t0 = std::chrono::steady_clock::now();
      const EnvelopeResult r = envelope(m, paths, &domain, o);
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      const EnvelopeReport& p = r.report;
      std::printf("%6d %-22s %9d %9d %8.1f %8.4f %8.4f %9.4f %9zu\n", n, std::string(envelope_scheme_name(s)).c_str(),
                  p.hexes_final, p.nodes_final, ms, double(p.new_hexes_positive_volume) / p.new_hexes,
                  double(p.new_hexes_positive_jacobians) / p.new_hexes, p.new_hexes_min_scaled_jacobian,
                  p.non_type0_boundary_hexes.size());
    }
  }
  // L-shaped block (a concave edge): 2n x 2n x n minus the quadrant i, j >= n.
  for (int n : {2, 4, 8}) {
    HexMesh m = test::block_mesh(2 * n, 2 * n, n, 1.0, [n](int i, int j, int) { return i < n || j < n; });
    const auto paths = test::label_prism_block(m, test::EnvelopePrismDomain::l_shape(n, 0.0));
    const auto domain = test::EnvelopePrismDomain::l_shape(n, 0.5);
    for (EnvelopeScheme s : {EnvelopeScheme::Mode1, EnvelopeScheme::DoubleMode2, EnvelopeScheme::DoubleNonIsomorphic}) {
      EnvelopeOptions o;
      o.scheme = s;
      if (argc > 2) o.slit_offset_fraction = std::atof(argv[2]);
      if (argc > 3) o.first_layer_fraction = std::atof(argv[3]);
      const EnvelopeResult r = envelope(m, paths, &domain, o);
      const EnvelopeReport& p = r.report;
      std::printf("L%5d %-22s %9d %9d %8s %8.4f %8.4f %9.4f %9zu\n", n, std::string(envelope_scheme_name(s)).c_str(),
                  p.hexes_final, p.nodes_final, "", double(p.new_hexes_positive_volume) / p.new_hexes,
                  double(p.new_hexes_positive_jacobians) / p.new_hexes, p.new_hexes_min_scaled_jacobian,
                  p.non_type0_boundary_hexes.size());
    }
  }
  return 0;
}
