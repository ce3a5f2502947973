// Exodus II (.exo) through Debian's libexodusii: one HEX8 element block, a node set per patch
// and per curve, a side set per patch, element variables (scaled Jacobian, Oddy, layer, boundary
// Type) and nodal variables (role, patch id, curve id, junction id) at time step 1.
#include "src/common/errors.hpp"
#include "src/mesh_io_internal.hpp"
#include "src/quality.hpp"

#ifdef HEXFORGE_WITH_EXODUS
#include <exodusII.h>
#endif

namespace hf::mesh_io_detail {

#ifdef HEXFORGE_WITH_EXODUS
namespace {

// Exodus HEX8 sides: 1 = 1-2-6-5, 2 = 2-3-7-6, 3 = 3-4-8-7, 4 = 1-5-8-4, 5 = 1-4-3-2, 6 = 5-6-7-8;
// kHexFaces order is -z, +z, -y, +x, +y, -x.
constexpr std::array<int, 6> kExodusSide = {5, 6, 1, 2, 3, 4};

struct ExodusFile {
  int id = -1;
  ~ExodusFile() {
    if (id >= 0) ex_close(id);
  }
};

void check(int rc, const char* call, const std::string& path) {
  if (rc < 0) throw IoError("writing Exodus file " + path + " failed in " + call + " (error " + std::to_string(rc) + ")");
}

}  // namespace

void write_exodus(const std::string& path, const HexMesh& mesh, const MeshWriteOptions& options) {
  const ExportSets sets = build_export_sets(mesh, options);
  const int n = mesh.node_count(), m = mesh.hex_count();
  write_atomically(path, [&](const std::string& temp) {
    ex_opts(EX_DEFAULT);  // report errors through return codes, never print or abort
    int cpu_ws = sizeof(double), io_ws = sizeof(double);
    ExodusFile f;
    f.id = ex_create(temp.c_str(), EX_CLOBBER, &cpu_ws, &io_ws);
    if (f.id < 0) throw IoError("cannot create Exodus file " + temp + " (for " + path + ")");
    const int node_sets = static_cast<int>(sets.patch_nodes.size() + sets.curve_nodes.size());
    const int side_sets = static_cast<int>(sets.patch_faces.size());
    check(ex_put_init(f.id, options.title.c_str(), 3, n, m, m > 0 ? 1 : 0, node_sets, side_sets), "ex_put_init", path);
    std::vector<double> x(n), y(n), z(n);
    for (int v = 0; v < n; ++v) x[v] = mesh.positions[v].x(), y[v] = mesh.positions[v].y(), z[v] = mesh.positions[v].z();
    check(ex_put_coord(f.id, x.data(), y.data(), z.data()), "ex_put_coord", path);
    char cx[] = "x", cy[] = "y", cz[] = "z";
    char* coord_names[3] = {cx, cy, cz};
    check(ex_put_coord_names(f.id, coord_names), "ex_put_coord_names", path);
    if (m > 0) {
      check(ex_put_block(f.id, EX_ELEM_BLOCK, 1, "HEX8", m, 8, 0, 0, 0), "ex_put_block", path);
      std::vector<int> conn;
      conn.reserve(8 * static_cast<std::size_t>(m));
      for (const Hex& h : mesh.hexes)
        for (int v : h) conn.push_back(v + 1);  // HEX8 uses the VTK corner order
      check(ex_put_conn(f.id, EX_ELEM_BLOCK, 1, conn.data(), nullptr, nullptr), "ex_put_conn", path);
      check(ex_put_name(f.id, EX_ELEM_BLOCK, 1, "hexes"), "ex_put_name", path);
    }
    int set_id = 1;
    for (const auto* group : {&sets.patch_nodes, &sets.curve_nodes})
      for (const NodeSet& s : *group) {
        std::vector<int> ids(s.nodes.begin(), s.nodes.end());
        for (int& v : ids) ++v;
        check(ex_put_set_param(f.id, EX_NODE_SET, set_id, static_cast<int64_t>(ids.size()), 0), "ex_put_set_param",
              path);
        check(ex_put_set(f.id, EX_NODE_SET, set_id, ids.data(), nullptr), "ex_put_set", path);
        check(ex_put_name(f.id, EX_NODE_SET, set_id, s.name.c_str()), "ex_put_name", path);
        ++set_id;
      }
    set_id = 1;
    for (const FaceSet& s : sets.patch_faces) {
      std::vector<int> elems, sides;
      for (const auto& [hex, face] : s.faces) elems.push_back(hex + 1), sides.push_back(kExodusSide[face]);
      check(ex_put_set_param(f.id, EX_SIDE_SET, set_id, static_cast<int64_t>(elems.size()), 0), "ex_put_set_param",
            path);
      check(ex_put_set(f.id, EX_SIDE_SET, set_id, elems.data(), sides.data()), "ex_put_set", path);
      check(ex_put_name(f.id, EX_SIDE_SET, set_id, s.name.c_str()), "ex_put_name", path);
      ++set_id;
    }

    std::vector<std::string> elem_names;
    std::vector<std::vector<double>> elem_values;
    if (options.write_quality) {
      std::vector<double> sj(m), oddy(m);
      for (int h = 0; h < m; ++h) {
        const HexCorners c = hex_corners(mesh, h);
        sj[h] = hex_scaled_jacobian(c);
        oddy[h] = hex_oddy(c);
      }
      elem_names.push_back("scaled_jacobian");
      elem_values.push_back(std::move(sj));
      elem_names.push_back("oddy");
      elem_values.push_back(std::move(oddy));
    }
    std::vector<double> layer(m, 0.0);
    for (int h = 0; h < m && !mesh.layer.empty(); ++h) layer[h] = static_cast<double>(mesh.layer[h]);
    elem_names.push_back("layer");
    elem_values.push_back(std::move(layer));
    if (!options.boundary_type.empty()) {
      elem_names.push_back("boundary_type");
      elem_values.emplace_back(options.boundary_type.begin(), options.boundary_type.end());
    }
    std::vector<std::string> node_names = {"role", "patch_id", "curve_id", "junction_id"};
    std::vector<std::vector<double>> node_values(4, std::vector<double>(n));
    for (int v = 0; v < n; ++v) {
      node_values[0][v] = static_cast<double>(node_role(mesh, v));
      node_values[1][v] = node_patch_id(mesh, v);
      node_values[2][v] = node_curve_id(mesh, v);
      node_values[3][v] = node_junction_id(mesh, v);
    }
    auto names_of = [](std::vector<std::string>& names) {
      std::vector<char*> p;
      for (std::string& s : names) p.push_back(s.data());
      return p;
    };
    const double time = 0.0;
    check(ex_put_time(f.id, 1, &time), "ex_put_time", path);
    if (m > 0) {
      std::vector<char*> en = names_of(elem_names);
      check(ex_put_variable_param(f.id, EX_ELEM_BLOCK, static_cast<int>(en.size())), "ex_put_variable_param", path);
      check(ex_put_variable_names(f.id, EX_ELEM_BLOCK, static_cast<int>(en.size()), en.data()), "ex_put_variable_names",
            path);
      for (std::size_t k = 0; k < elem_values.size(); ++k)
        check(ex_put_var(f.id, 1, EX_ELEM_BLOCK, static_cast<int>(k + 1), 1, m, elem_values[k].data()), "ex_put_var",
              path);
    }
    if (n > 0) {
      std::vector<char*> nn = names_of(node_names);
      check(ex_put_variable_param(f.id, EX_NODAL, static_cast<int>(nn.size())), "ex_put_variable_param", path);
      check(ex_put_variable_names(f.id, EX_NODAL, static_cast<int>(nn.size()), nn.data()), "ex_put_variable_names", path);
      for (std::size_t k = 0; k < node_values.size(); ++k)
        check(ex_put_var(f.id, 1, EX_NODAL, static_cast<int>(k + 1), 1, n, node_values[k].data()), "ex_put_var", path);
    }
    const int rc = ex_close(f.id);
    f.id = -1;
    check(rc, "ex_close", path);
  });
}

#else

void write_exodus(const std::string& path, const HexMesh&, const MeshWriteOptions&) {
  throw OptionError("format", "cannot write " + path +
                                  ": this hexforge was built without Exodus II support (install libexodusii-dev)");
}

#endif

}  // namespace hf::mesh_io_detail
