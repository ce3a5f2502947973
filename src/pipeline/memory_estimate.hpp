#pragma once
// One estimate of a run's peak memory, made from the surface and the cell size before anything
// large is allocated, so that a grid of 10^10 cells is refused with a message instead of ending in
// bad_alloc or the OOM killer. Rough by design (within about 2x on the bench models): it guards
// against runs that are orders of magnitude too large, it does not predict RSS.
#include <string>

#include "src/pipeline/pipeline.hpp"

namespace hf {

struct MemoryEstimate {
  double distance_field_bytes = 0.0;  // active voxels of the narrow band, with meshToVolume's temporaries
  double grid_bytes = 0.0;            // per-cell state of the box grid (classification, labels)
  double mesh_bytes = 0.0;            // the hex mesh and everything per hex after it (smoothing parts, quality)
  double total_bytes() const { return distance_field_bytes + grid_bytes + mesh_bytes; }
  std::string text() const;           // "about 12.3 GiB (distance field 10.1, grid 1.2, mesh 1.0)"
};

// The estimate for `surface` meshed at `cell_size_world` with resolved `options`.
MemoryEstimate estimate_run_memory(const SurfaceMesh& surface, const PipelineOptions& options, double cell_size_world);

// Physical memory in bytes, lowered to the cgroup limit (memory.max) or RLIMIT_AS when those are
// smaller; 0 when unknown.
double available_memory_bytes();

// The limit a run is held to: options.max_memory_gb, or half of available_memory_bytes() (no limit
// when that is unknown).
double memory_limit_bytes(const PipelineOptions& options);

// Throws OptionError("max-memory-gb") naming the estimate, the limit and what to change when the
// estimate exceeds the limit.
void require_memory_within_limit(const SurfaceMesh& surface, const PipelineOptions& options, double cell_size_world);

}  // namespace hf
