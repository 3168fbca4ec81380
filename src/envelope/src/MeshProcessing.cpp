// Mesh cleaning, smoothing and decimation with OpenMesh.

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModNormalFlippingT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>
#include <algorithm>
#include <stdexcept>

#include "EnvelopeInternal.h"

namespace skelfit::envelope::detail {
namespace {

using Mesh = OpenMesh::TriMesh_ArrayKernelT<>;

// Taubin's lambda|mu smoothing: a shrinking step and an inflating one (pass band ~0.1).
constexpr float kTaubinLambda = 0.5f;
constexpr float kTaubinMu = -0.53f;
// Decimation never turns a face normal by more than this (degrees): no fold-overs.
constexpr float kMaxNormalDeviationDegrees = 60.0f;

double signedVolume(const TriangleMesh& mesh) {
  double volume = 0.0;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d a = mesh.vertices[t[0]].cast<double>();
    const Eigen::Vector3d b = mesh.vertices[t[1]].cast<double>();
    const Eigen::Vector3d c = mesh.vertices[t[2]].cast<double>();
    volume += a.dot(b.cross(c)) / 6.0;
  }
  return volume;
}

// Keeps the face-connected components holding at least minFaces faces.
void removeSmallComponents(Mesh* mesh, size_t minFaces) {
  std::vector<int> component(mesh->n_faces(), -1);
  std::vector<size_t> sizes;
  std::vector<Mesh::FaceHandle> stack;
  for (Mesh::FaceHandle seed : mesh->faces()) {
    if (component[seed.idx()] >= 0) continue;
    const int id = static_cast<int>(sizes.size());
    sizes.push_back(0);
    stack.push_back(seed);
    component[seed.idx()] = id;
    while (!stack.empty()) {
      const Mesh::FaceHandle f = stack.back();
      stack.pop_back();
      ++sizes[id];
      for (Mesh::FaceHandle g : mesh->ff_range(f)) {
        if (component[g.idx()] < 0) {
          component[g.idx()] = id;
          stack.push_back(g);
        }
      }
    }
  }
  const size_t largest = sizes.empty() ? 0 : *std::max_element(sizes.begin(), sizes.end());
  bool deleted = false;
  for (Mesh::FaceHandle f : mesh->faces()) {
    const size_t size = sizes[component[f.idx()]];
    if (size < minFaces && size < largest) {
      mesh->delete_face(f, true);
      deleted = true;
    }
  }
  if (deleted) mesh->garbage_collection();
}

// Collapses an edge of every face whose area is negligible, when that keeps the mesh manifold.
void removeDegenerateFaces(Mesh* mesh, double minArea) {
  bool collapsed = false;
  for (Mesh::FaceHandle f : mesh->faces()) {
    if (mesh->status(f).deleted()) continue;
    if (mesh->calc_face_area(f) >= minArea) continue;
    Mesh::HalfedgeHandle shortest;
    float shortestLength = std::numeric_limits<float>::max();
    for (Mesh::HalfedgeHandle h : mesh->fh_range(f)) {
      const float length = mesh->calc_edge_length(h);
      if (length < shortestLength && mesh->is_collapse_ok(h)) {
        shortestLength = length;
        shortest = h;
      }
    }
    if (shortest.is_valid()) {
      mesh->collapse(shortest);
      collapsed = true;
    }
  }
  if (collapsed) mesh->garbage_collection();
}

void taubinSmooth(Mesh* mesh, int iterations) {
  std::vector<Mesh::Point> moved(mesh->n_vertices());
  for (int iteration = 0; iteration < 2 * iterations; ++iteration) {
    const float factor = iteration % 2 == 0 ? kTaubinLambda : kTaubinMu;
    for (Mesh::VertexHandle v : mesh->vertices()) {
      Mesh::Point sum(0, 0, 0);
      int count = 0;
      for (Mesh::VertexHandle w : mesh->vv_range(v)) {
        sum += mesh->point(w);
        ++count;
      }
      const Mesh::Point& p = mesh->point(v);
      moved[v.idx()] = count > 0 ? p + factor * (sum / static_cast<float>(count) - p) : p;
    }
    for (Mesh::VertexHandle v : mesh->vertices()) mesh->set_point(v, moved[v.idx()]);
  }
}

}  // namespace

TriangleMesh processMesh(const TriangleMesh& soup, const EnvelopeSettings& settings) {
  // Flying edges orients all triangles alike; make them face outward.
  const bool flip = signedVolume(soup) < 0;
  Mesh mesh;
  mesh.request_vertex_status();
  mesh.request_edge_status();
  mesh.request_face_status();
  std::vector<Mesh::VertexHandle> handles;
  handles.reserve(soup.vertices.size());
  for (const Eigen::Vector3f& p : soup.vertices) {
    handles.push_back(mesh.add_vertex(Mesh::Point(p.x(), p.y(), p.z())));
  }
  for (const auto& t : soup.triangles) {
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;
    if (flip) {
      mesh.add_face(handles[t[0]], handles[t[2]], handles[t[1]]);
    } else {
      mesh.add_face(handles[t[0]], handles[t[1]], handles[t[2]]);
    }
  }
  // Vertices left without faces.
  mesh.delete_isolated_vertices();
  mesh.garbage_collection();

  const size_t minFaces =
      static_cast<size_t>(settings.smallComponentFraction * static_cast<double>(mesh.n_faces()));
  removeSmallComponents(&mesh, std::max<size_t>(minFaces, 1));
  const double cell = settings.gridMm * settings.gridMm;
  removeDegenerateFaces(&mesh, 1e-6 * cell);
  taubinSmooth(&mesh, settings.smoothingIterations);

  if (static_cast<int>(mesh.n_faces()) > settings.faceBudget) {
    mesh.request_face_normals();
    mesh.update_face_normals();
    using Decimater = OpenMesh::Decimater::DecimaterT<Mesh>;
    Decimater decimater(mesh);
    OpenMesh::Decimater::ModQuadricT<Mesh>::Handle quadric;
    OpenMesh::Decimater::ModNormalFlippingT<Mesh>::Handle normalFlipping;
    decimater.add(quadric);
    decimater.add(normalFlipping);
    decimater.module(quadric).unset_max_err();
    decimater.module(normalFlipping).set_max_normal_deviation(kMaxNormalDeviationDegrees);
    if (!decimater.initialize()) throw std::runtime_error("envelope: decimation set-up failed");
    decimater.decimate_to_faces(0, static_cast<size_t>(settings.faceBudget));
    mesh.garbage_collection();
  }
  removeDegenerateFaces(&mesh, 1e-6 * cell);

  TriangleMesh result;
  result.vertices.reserve(mesh.n_vertices());
  for (Mesh::VertexHandle v : mesh.vertices()) {
    const Mesh::Point& p = mesh.point(v);
    result.vertices.emplace_back(p[0], p[1], p[2]);
  }
  result.triangles.reserve(mesh.n_faces());
  for (Mesh::FaceHandle f : mesh.faces()) {
    std::array<int, 3> t{};
    int k = 0;
    for (Mesh::VertexHandle v : mesh.fv_range(f)) t[k++] = v.idx();
    result.triangles.push_back(t);
  }
  return result;
}

std::vector<Eigen::Vector3f> vertexNormals(const TriangleMesh& mesh) {
  std::vector<Eigen::Vector3f> normals(mesh.vertices.size(), Eigen::Vector3f::Zero());
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3f n = (mesh.vertices[t[1]] - mesh.vertices[t[0]])
                                  .cross(mesh.vertices[t[2]] - mesh.vertices[t[0]]);
    for (int k = 0; k < 3; ++k) normals[t[k]] += n;
  }
  for (Eigen::Vector3f& n : normals) {
    const float length = n.norm();
    n = length > 0 ? Eigen::Vector3f(n / length) : Eigen::Vector3f::UnitY();
  }
  return normals;
}

}  // namespace skelfit::envelope::detail
