#pragma once
// Characteristic curves, junctions and surface patches of a surface (the paper's
// "mathematical representation of the boundary"). Plain data; find_features() builds it.
#include <vector>

#include "geometry/surface_mesh.hpp"

namespace hf {

struct CharacteristicCurve {
  // Surface vertex ids along the curve, in order. Open: first and last are its end points.
  // Closed: the polyline wraps from the last vertex back to the first (first is not repeated).
  std::vector<int> vertices;
  bool closed = false;
  // Junction ids (index into FeatureGraph::junctions) at the two ends of an open curve;
  // -1 marks an isolated end point (a curve end that is no junction). Both -1 when closed.
  int start_junction = -1;
  int end_junction = -1;
  // The surface patches on the two sides of the curve (equal if the curve lies inside one patch,
  // e.g. a crease added by a feature file that does not separate patches).
  int patch_left = -1;
  int patch_right = -1;
};

struct Junction {
  int vertex = -1;           // surface vertex id
  std::vector<int> curves;   // curves that end here (a closed curve never does)
};

struct FeatureGraph {
  std::vector<CharacteristicCurve> curves;
  std::vector<Junction> junctions;
  std::vector<int> patch_of_triangle;  // one per surface triangle, in [0, patch_count)
  int patch_count = 0;
};

}  // namespace hf
