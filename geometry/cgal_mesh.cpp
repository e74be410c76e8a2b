// Thin CGAL adapter (C++17) behind the C API of uhpc/geometry.h: mesh reading and checking,
// exact point-in-mesh and mesh-mesh intersection. Nothing else in geometry/ sees CGAL; this is
// the only translation unit that includes it (CGAL compiles slowly).
extern "C" {
#include "uhpc/core.h"
#include "uhpc/scene.h"
}
#include "uhpc/geometry.h"
#include "geom_internal.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/IO/polygon_soup_io.h>
#include <CGAL/Polygon_mesh_processing/repair_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Polygon_mesh_processing/repair_self_intersections.h>
#include <CGAL/Polygon_mesh_processing/repair_degeneracies.h>
#include <CGAL/Polygon_mesh_processing/shape_predicates.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Polygon_mesh_processing/triangulate_faces.h>
#include <CGAL/Polygon_mesh_processing/intersection.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_face_graph_triangle_primitive.h>
#include <CGAL/Side_of_triangle_mesh.h>
#include <CGAL/boost/graph/helpers.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <exception>
#include <fstream>
#include <sstream>
#include <string>
#include <memory>
#include <sys/stat.h>
#include <vector>

namespace
{
typedef CGAL::Exact_predicates_inexact_constructions_kernel K;
typedef K::Point_3 P;
typedef CGAL::Surface_mesh<P> Mesh;
typedef CGAL::AABB_face_graph_triangle_primitive<Mesh> Primitive;
typedef CGAL::AABB_traits<K, Primitive> Traits;
typedef CGAL::AABB_tree<Traits> Tree;
typedef CGAL::Side_of_triangle_mesh<Mesh, K> Side;
namespace PMP = CGAL::Polygon_mesh_processing;

struct Impl {
    Mesh mesh;
    std::unique_ptr<Tree> tree;
    std::unique_ptr<Side> side; // uses *tree
};

typedef std::vector<std::vector<std::size_t>> Polys;

bool tri_degenerate(const std::vector<P> &pts, const std::vector<std::size_t> &p)
{
    for (std::size_t a = 0; a < p.size(); a++)
        for (std::size_t b = a + 1; b < p.size(); b++)
            if (p[a] == p[b])
                return true;
    return p.size() == 3 && CGAL::collinear(pts[p[0]], pts[p[1]], pts[p[2]]);
}

// Checks and documented repairs, in the order in which a failure is most informative.
int check_and_build(const char *what, std::vector<P> &pts, Polys &polys, const uhpc_mesh_opts *o,
                    uhpc_mesh *m)
{
    if (polys.empty() || pts.empty())
        return uhpc_error_set(UHPC_EFORMAT, "%s: mesh is empty (no faces)", what);
    for (std::size_t i = 0; i < pts.size(); i++)
        if (!std::isfinite(pts[i].x()) || !std::isfinite(pts[i].y()) || !std::isfinite(pts[i].z()))
            return uhpc_error_set(
                UHPC_EFORMAT, "%s: vertex %zu has a non-finite coordinate (NaN or inf)", what, i);
    for (std::size_t f = 0; f < polys.size(); f++) {
        if (polys[f].size() < 3)
            return uhpc_error_set(UHPC_EFORMAT, "%s: face %zu has %zu vertices, expected >= 3",
                                  what, f, polys[f].size());
        for (std::size_t idx : polys[f])
            if (idx >= pts.size())
                return uhpc_error_set(UHPC_EFORMAT,
                                      "%s: face %zu uses vertex %zu, but there are only %zu", what,
                                      f, idx, pts.size());
    }
    double u = o && o->unit > 0 ? o->unit : 1.0;
    if (u != 1.0)
        for (auto &p : pts)
            p = P(p.x() * u, p.y() * u, p.z() * u);
    // STL stores every triangle with its own corners: identical points become one vertex
    m->merged_vertices = PMP::merge_duplicate_points_in_polygon_soup(pts, polys);
    std::size_t ndeg = 0, first = 0;
    for (std::size_t f = 0; f < polys.size(); f++)
        if (tri_degenerate(pts, polys[f]) && ndeg++ == 0)
            first = f;
    if (ndeg && !(o && o->repair))
        return uhpc_error_set(UHPC_EFORMAT,
                              "%s: %zu degenerate (zero-area) faces, the first is face %zu; "
                              "use --repair to remove them",
                              what, ndeg, first);
    if (ndeg) {
        // repeated-index faces are dropped here; zero-area faces with distinct corners are
        // collapsed on the mesh below (dropping them would open a crack)
        Polys keep;
        for (auto &p : polys) {
            bool rep = false;
            for (std::size_t a = 0; a < p.size(); a++)
                for (std::size_t b = a + 1; b < p.size(); b++)
                    rep = rep || p[a] == p[b];
            if (!rep)
                keep.push_back(p);
        }
        polys.swap(keep);
        PMP::remove_isolated_points_in_polygon_soup(pts, polys);
    }
    if (!PMP::is_polygon_soup_a_polygon_mesh(polys)) {
        if (!PMP::orient_polygon_soup(pts, polys))
            return uhpc_error_set(UHPC_EFORMAT,
                                  "%s: mesh is not manifold (an edge shared by more than two "
                                  "faces, or a vertex joining separate sheets)",
                                  what);
        m->reoriented = 1;
    }
    Impl *im = new Impl;
    std::unique_ptr<Impl> guard(im);
    Mesh &mesh = im->mesh;
    PMP::polygon_soup_to_polygon_mesh(pts, polys, mesh);
    if (!CGAL::is_triangle_mesh(mesh))
        PMP::triangulate_faces(mesh);
    std::size_t border = 0;
    for (auto h : mesh.halfedges())
        if (mesh.is_border(h))
            border++;
    if (border)
        return uhpc_error_set(UHPC_EFORMAT,
                              "%s: mesh is open (%zu border edges); a grain must be a closed "
                              "surface",
                              what, border);
    if (ndeg) {
        std::size_t before = mesh.number_of_faces();
        PMP::remove_degenerate_faces(mesh);
        mesh.collect_garbage();
        m->degenerate_removed = ndeg;
        if (mesh.number_of_faces() == 0 || mesh.number_of_faces() > before)
            return uhpc_error_set(UHPC_EFORMAT, "%s: removing degenerate faces left no mesh", what);
        for (auto f : mesh.faces())
            if (PMP::is_degenerate_triangle_face(f, mesh))
                return uhpc_error_set(UHPC_EFORMAT, "%s: degenerate faces could not be removed",
                                      what);
    }
    if (PMP::does_self_intersect(mesh)) {
        std::vector<std::pair<Mesh::Face_index, Mesh::Face_index>> pairs;
        PMP::self_intersections(mesh, std::back_inserter(pairs));
        if (!(o && o->repair))
            return uhpc_error_set(UHPC_EFORMAT,
                                  "%s: mesh self-intersects (%zu pairs of crossing faces); use "
                                  "--repair to try CGAL's self-intersection removal",
                                  what, pairs.size());
        // the enclosed (signed) volume before and after: the removal cuts material away or
        // fills pockets, and a grain whose volume moved by more than 1 % is another grain
        double v0 = std::fabs(PMP::volume(mesh));
        bool ok = PMP::experimental::remove_self_intersections(mesh);
        mesh.collect_garbage();
        if (!ok || PMP::does_self_intersect(mesh) || !CGAL::is_closed(mesh))
            return uhpc_error_set(UHPC_EFORMAT,
                                  "%s: mesh self-intersects (%zu pairs of crossing faces) and "
                                  "CGAL could not repair it",
                                  what, pairs.size());
        double v1 = std::fabs(PMP::volume(mesh));
        m->repair_volume_change = v0 > 0 ? (v1 - v0) / v0 : 0;
        if (std::fabs(m->repair_volume_change) > 0.01 && !o->force)
            return uhpc_error_set(UHPC_EFORMAT,
                                  "%s: repairing the self-intersections (%zu pairs of crossing "
                                  "faces) changes the volume by %+.2f %% (more than 1 %%); use "
                                  "--force to accept it",
                                  what, pairs.size(), 100 * m->repair_volume_change);
        m->self_intersections_repaired = 1;
    }
    if (!PMP::is_outward_oriented(mesh)) {
        PMP::reverse_face_orientations(mesh);
        m->reversed = 1;
    }
    double vol = PMP::volume(mesh);
    if (!(vol > 0))
        return uhpc_error_set(UHPC_EFORMAT, "%s: mesh encloses no volume (%g m^3)", what, vol);
    mesh.collect_garbage();

    m->nv = mesh.number_of_vertices();
    m->nf = mesh.number_of_faces();
    m->v = (double *)uhpc_malloc(3 * m->nv * sizeof(double), "mesh vertices");
    m->f = (int32_t *)uhpc_malloc(3 * m->nf * sizeof(int32_t), "mesh faces");
    if (!m->v || !m->f)
        return -1;
    for (auto v : mesh.vertices()) {
        const P &p = mesh.point(v);
        std::size_t i = (std::size_t)v;
        m->v[3 * i] = p.x();
        m->v[3 * i + 1] = p.y();
        m->v[3 * i + 2] = p.z();
    }
    std::size_t k = 0;
    for (auto f : mesh.faces()) {
        int c = 0;
        for (auto v : CGAL::vertices_around_face(mesh.halfedge(f), mesh))
            m->f[3 * k + c++] = (int32_t)(std::size_t)v;
        k++;
    }
    m->volume = vol;
    m->area = PMP::area(mesh);
    im->tree.reset(new Tree(faces(mesh).first, faces(mesh).second, mesh));
    im->tree->build();
    im->side.reset(new Side(*im->tree));
    m->impl = guard.release();
    return 0;
}

// CGAL's STL reader merges corners through std::map<Point>, in which a NaN compares equivalent
// to every point, so a NaN corner would silently become some other vertex. Binary STL is a fixed
// layout (84-byte header + count, 50 bytes per facet), so the raw floats are checked first.
// Returns the first facet with a non-finite corner, or -1.
long stl_binary_nonfinite(const char *path)
{
    FILE *f = std::fopen(path, "rb");
    if (!f)
        return -1;
    unsigned char hdr[84];
    long bad = -1;
    if (std::fread(hdr, 1, 84, f) == 84) {
        uint32_t n;
        std::memcpy(&n, hdr + 80, 4);
        std::fseek(f, 0, SEEK_END);
        long size = std::ftell(f);
        if (size == 84 + 50L * (long)n) {
            std::fseek(f, 84, SEEK_SET);
            unsigned char rec[50];
            for (uint32_t t = 0; t < n && bad < 0; t++) {
                if (std::fread(rec, 1, 50, f) != 50)
                    break;
                for (int k = 3; k < 12 && bad < 0; k++) {
                    float x;
                    std::memcpy(&x, rec + 4 * k, 4);
                    if (!std::isfinite(x))
                        bad = (long)t;
                }
            }
        }
    }
    std::fclose(f);
    return bad;
}

// A binary STL whose length disagrees with its triangle count is truncated or padded: CGAL
// would read it short and report the missing triangles as an open mesh. ASCII files start with
// "solid" and contain "facet"; everything else is taken as binary.
int stl_binary_size_check(const char *path)
{
    FILE *f = std::fopen(path, "rb");
    if (!f)
        return 0;
    char head[1024];
    size_t got = std::fread(head, 1, sizeof head - 1, f);
    head[got] = 0;
    std::fseek(f, 0, SEEK_END);
    long size = std::ftell(f);
    std::fclose(f);
    if (got >= 5 && !std::strncmp(head, "solid", 5) && std::strstr(head + 5, "facet"))
        return 0; // ASCII
    if (size < 84)
        return uhpc_error_set(UHPC_EFORMAT,
                              "%s: binary STL of %ld bytes is shorter than its 84-byte header",
                              path, size);
    uint32_t n;
    std::memcpy(&n, head + 80, 4);
    long want = 84 + 50L * (long)n;
    if (size != want)
        return uhpc_error_set(UHPC_EFORMAT,
                              "%s: binary STL declares %u triangles (%ld bytes) but the file has "
                              "%ld bytes (%s)",
                              path, n, want, size, size < want ? "truncated" : "trailing data");
    return 0;
}

// A whole token as a decimal integer (no fraction, no exponent).
bool token_integer(const std::string &t, long long *v)
{
    if (t.empty())
        return false;
    char *end = nullptr;
    errno = 0;
    long long x = std::strtoll(t.c_str(), &end, 10);
    if (errno || *end)
        return false;
    *v = x;
    return true;
}

// CGAL's PLY header parser adds each "property" line to the last "element" declared, and with
// none declared yet it writes through back() of an empty vector (a crash on a header whose first
// element line is misspelt). The header is read here first, line by line as CGAL reads it (the
// first two lines are the signature and the format), and such a property is refused. Its
// vertex reader also crashes on integer coordinates (it reads x, y, z as floating point only),
// so the vertex coordinates must be declared float or double.
int ply_header_check(const char *path, long long fsize)
{
    std::ifstream in(path, std::ios::binary);
    std::string line;
    bool element = false;
    std::string elem;
    int have = 0; // bits of the vertex coordinates x, y, z declared
    for (long n = 1; std::getline(in, line); n++) {
        if (n <= 2)
            continue;
        std::istringstream iss(line);
        std::string key;
        if (!(iss >> key))
            return 0; // CGAL refuses a blank header line itself
        if ((key == "end_header" || key == "element") && elem == "vertex" && have != 7)
            return uhpc_error_set(UHPC_EFORMAT,
                                  "%s: PLY header line %ld: the vertex element lacks a float x, y "
                                  "or z",
                                  path, n);
        if (key == "end_header")
            return 0;
        if (key == "element") {
            element = true;
            elem.clear();
            std::string count;
            iss >> elem >> count;
            // CGAL reads as many records as the header declares, past the end of the data: a
            // count of 1e9 in a small file grew its vertex vector to gigabytes. Every record
            // takes at least one byte.
            long long k;
            if (!token_integer(count, &k) || k < 0 || k > fsize)
                return uhpc_error_set(UHPC_EFORMAT,
                                      "%s: PLY header line %ld: element %s count \"%s\", expected "
                                      "an integer 0..%lld (the file's size in bytes)",
                                      path, n, elem.c_str(), count.c_str(), fsize);
        } else if (key == "property" && !element) {
            return uhpc_error_set(UHPC_EFORMAT,
                                  "%s: PLY header line %ld declares a property before any "
                                  "element line",
                                  path, n);
        } else if (key == "property" && elem == "vertex") {
            std::string type, name, a, b;
            iss >> type >> name;
            if (type == "list") { // list COUNT_TYPE ITEM_TYPE NAME
                iss >> a >> b;
                name = b;
            }
            bool coord = name == "x" || name == "y" || name == "z";
            bool real =
                type == "float" || type == "double" || type == "float32" || type == "float64";
            if (coord && !real)
                return uhpc_error_set(UHPC_EFORMAT,
                                      "%s: PLY header line %ld: vertex coordinate %s is of type "
                                      "%s, expected float or double",
                                      path, n, name.c_str(), type.c_str());
            if (coord)
                have |= 1 << (name[0] - 'x');
        }
    }
    return 0;
}

// CGAL's ASCII OFF reader sizes each face's index vector from the corner count its line
// declares before it reads the indices, and reads the indices as doubles cast to size_t: a
// face of 1e18 corners asks for exabytes, an index of 1e30 is undefined behaviour. The file is
// read here first, a line a record as the format has it (header, counts, vertex lines, face
// lines; '#' starts a comment), and such a line is refused with its number.
int off_check(const char *path, long long fsize)
{
    std::ifstream in(path, std::ios::binary);
    std::string line;
    long n = 0;
    std::vector<std::string> tok;
    auto next = [&]() -> bool {
        while (std::getline(in, line)) {
            n++;
            std::size_t h = line.find('#');
            if (h != std::string::npos)
                line.erase(h);
            std::istringstream iss(line);
            tok.clear();
            std::string t;
            while (iss >> t)
                tok.push_back(t);
            if (!tok.empty())
                return true;
        }
        return false;
    };
    if (!next())
        return 0; // empty: CGAL's own message
    const std::string head = tok[0];
    if (head.size() < 3 || head.compare(head.size() - 3, 3, "OFF") != 0)
        return uhpc_error_set(UHPC_EFORMAT,
                              "%s: cannot parse: line %ld starts with \"%s\", expected an OFF "
                              "header",
                              path, n, head.c_str());
    if (head.find_first_not_of("STCN", 0) != head.size() - 3)
        return uhpc_error_set(UHPC_EFORMAT,
                              "%s: line %ld: OFF variant \"%s\" is not read (expected OFF, COFF, "
                              "NOFF or STOFF in 3-D)",
                              path, n, head.c_str());
    std::vector<std::string> cnt(tok.begin() + 1, tok.end());
    if (!cnt.empty() && cnt[0] == "BINARY")
        return uhpc_error_set(UHPC_EFORMAT, "%s: binary OFF is not read; save it as ASCII OFF",
                              path);
    if (cnt.empty()) {
        if (!next())
            return uhpc_error_set(UHPC_EFORMAT, "%s: OFF without vertex and face counts", path);
        cnt = tok;
    }
    long long nv, nf;
    if (cnt.size() < 2 || !token_integer(cnt[0], &nv) || !token_integer(cnt[1], &nf) || nv < 0 ||
        nf < 0)
        return uhpc_error_set(UHPC_EFORMAT,
                              "%s: line %ld: expected the vertex and face counts (two integers)",
                              path, n);
    // every vertex and face line takes at least two bytes
    if (nv > fsize / 2 || nf > fsize / 2)
        return uhpc_error_set(UHPC_EFORMAT,
                              "%s: line %ld declares %lld vertices and %lld faces, more than its "
                              "%lld bytes can hold",
                              path, n, nv, nf, fsize);
    for (long long v = 0; v < nv; v++) {
        if (!next())
            return 0; // short file: CGAL's own message
        // three coordinates on the vertex's own line, or CGAL's records and these part ways
        for (int k = 0; k < 3; k++) {
            char *end = nullptr;
            double x = k < (int)tok.size() ? std::strtod(tok[k].c_str(), &end) : NAN;
            if (k >= (int)tok.size() || *end || !std::isfinite(x))
                return uhpc_error_set(UHPC_EFORMAT,
                                      "%s: line %ld: vertex %lld needs three finite coordinates",
                                      path, n, v);
        }
    }
    for (long long f = 0; f < nf; f++) {
        if (!next())
            return 0;
        long long k;
        if (!token_integer(tok[0], &k) || k < 0 || k > (long long)tok.size() - 1)
            return uhpc_error_set(UHPC_EFORMAT,
                                  "%s: line %ld: face %lld declares \"%s\" corners with %zu "
                                  "values on its line",
                                  path, n, f, tok[0].c_str(), tok.size() - 1);
        for (long long i = 1; i <= k; i++) {
            long long ix;
            if (!token_integer(tok[i], &ix) || ix < 0 || ix >= nv)
                return uhpc_error_set(UHPC_EFORMAT,
                                      "%s: line %ld: face %lld corner \"%s\" is not a vertex "
                                      "index 0..%lld",
                                      path, n, f, tok[i].c_str(), nv - 1);
        }
    }
    return 0;
}

// Shells: sets of faces connected through shared vertices (after merging equal points).
std::size_t soup_components(std::size_t npts, const Polys &polys, std::vector<std::size_t> &comp)
{
    std::vector<std::size_t> up(npts);
    for (std::size_t i = 0; i < npts; i++)
        up[i] = i;
    auto find = [&](std::size_t x) {
        while (up[x] != x)
            x = up[x] = up[up[x]];
        return x;
    };
    for (auto &p : polys)
        for (std::size_t a = 1; a < p.size(); a++)
            up[find(p[a])] = find(p[0]);
    std::vector<std::size_t> id(npts, (std::size_t)-1);
    std::size_t nc = 0;
    comp.resize(polys.size());
    for (std::size_t f = 0; f < polys.size(); f++) {
        std::size_t r = find(polys[f][0]);
        if (id[r] == (std::size_t)-1)
            id[r] = nc++;
        comp[f] = id[r];
    }
    return nc;
}

int ext_ok(const char *path)
{
    const char *dot = std::strrchr(path, '.');
    if (!dot)
        return 0;
    const char *ok[] = {".stl", ".STL", ".off", ".OFF", ".ply", ".PLY", ".obj", ".OBJ"};
    for (const char *e : ok)
        if (!std::strcmp(dot, e))
            return 1;
    return 0;
}
} // namespace

extern "C" int uhpc_mesh_load_shells(const char *path, const uhpc_mesh_opts *o, uhpc_mesh **out,
                                     size_t *nout)
{
    *out = NULL;
    *nout = 0;
    struct stat st;
    if (stat(path, &st) != 0)
        return uhpc_error_set(UHPC_ENOTFOUND, "%s: no such file", path);
    if (!ext_ok(path))
        return uhpc_error_set(UHPC_EFORMAT,
                              "%s: unknown mesh type, expected .stl, .off, .ply or .obj", path);
    const char *dot = std::strrchr(path, '.');
    if (dot && (!std::strcmp(dot, ".stl") || !std::strcmp(dot, ".STL"))) {
        if (st.st_size > 0 && stl_binary_size_check(path))
            return -1;
        long bad = stl_binary_nonfinite(path);
        if (bad >= 0)
            return uhpc_error_set(
                UHPC_EFORMAT, "%s: facet %ld has a non-finite coordinate (NaN or inf)", path, bad);
    }
    if (dot && (!std::strcmp(dot, ".ply") || !std::strcmp(dot, ".PLY")) &&
        ply_header_check(path, (long long)st.st_size))
        return -1;
    if (dot && (!std::strcmp(dot, ".off") || !std::strcmp(dot, ".OFF")) &&
        off_check(path, (long long)st.st_size))
        return -1;
    uhpc_mesh *ms = NULL;
    size_t built = 0;
    try {
        std::vector<P> pts;
        Polys polys;
        if (!CGAL::IO::read_polygon_soup(std::string(path), pts, polys,
                                         CGAL::parameters::verbose(false))) {
            if (st.st_size == 0)
                return uhpc_error_set(UHPC_EFORMAT, "%s: mesh is empty (0 bytes)", path);
            return uhpc_error_set(UHPC_EFORMAT,
                                  "%s: cannot parse the mesh (malformed file, or non-numeric "
                                  "coordinates such as NaN)",
                                  path);
        }
        std::size_t nc = 1, merged0 = 0;
        std::vector<std::size_t> comp;
        bool finite = true;
        for (auto &p : pts)
            finite = finite && std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z());
        // faces of fewer than 3 corners (a PLY/OFF face list of length 0 is legal syntax) and
        // out-of-range corners are left to check_and_build to report: the shell split below
        // indexes each face's first corner
        bool indices_ok = true;
        for (auto &p : polys) {
            indices_ok = indices_ok && p.size() >= 3;
            for (std::size_t idx : p)
                indices_ok = indices_ok && idx < pts.size();
        }
        if (finite && indices_ok && !polys.empty()) {
            // duplicates merged first so that an STL's per-triangle corners connect
            merged0 = PMP::merge_duplicate_points_in_polygon_soup(pts, polys);
            nc = soup_components(pts.size(), polys, comp);
        }
        if (nc > 1 && !(o && o->split_shells))
            return uhpc_error_set(UHPC_EFORMAT,
                                  "%s: mesh has %zu shells (separate surfaces); a grain must be "
                                  "one closed surface; use --split-shells to take each as a grain",
                                  path, nc);
        ms = (uhpc_mesh *)uhpc_calloc(nc, sizeof *ms, "mesh shells");
        if (!ms)
            return -1;
        for (std::size_t c = 0; c < nc; c++) {
            std::vector<P> cp = pts;
            Polys cpolys;
            if (nc == 1)
                cpolys = polys;
            else
                for (std::size_t f = 0; f < polys.size(); f++)
                    if (comp[f] == c)
                        cpolys.push_back(polys[f]);
            if (nc > 1)
                PMP::remove_isolated_points_in_polygon_soup(cp, cpolys);
            uhpc_mesh *m = &ms[c];
            std::snprintf(m->path, sizeof m->path, "%s", path);
            m->shell = nc > 1 ? (int)c + 1 : 0;
            m->shells = (int)nc;
            char what[1100];
            if (nc > 1)
                std::snprintf(what, sizeof what, "%s (shell %zu of %zu)", path, c + 1, nc);
            else
                std::snprintf(what, sizeof what, "%s", path);
            if (check_and_build(what, cp, cpolys, o, m)) {
                uhpc_mesh_free(m);
                goto fail;
            }
            uhpc_mesh_finish(m);
            if (nc == 1)
                m->merged_vertices += merged0;
            built++;
        }
        *out = ms;
        *nout = nc;
        return 0;
    } catch (const std::exception &e) {
        uhpc_error_set(UHPC_EFORMAT, "%s: CGAL failed on this mesh: %s", path, e.what());
    } catch (...) {
        uhpc_error_set(UHPC_EINTERNAL, "%s: CGAL failed on this mesh", path);
    }
fail:
    for (size_t c = 0; c < built; c++)
        uhpc_mesh_free(&ms[c]);
    free(ms);
    return -1;
}

extern "C" int uhpc_mesh_load(const char *path, const uhpc_mesh_opts *o, uhpc_mesh *m)
{
    std::memset(m, 0, sizeof *m);
    uhpc_mesh_opts one = o ? *o : uhpc_mesh_opts{1.0, 0, 0, 0};
    one.split_shells = 0;
    uhpc_mesh *ms;
    size_t n;
    if (uhpc_mesh_load_shells(path, &one, &ms, &n))
        return -1;
    *m = ms[0];
    free(ms);
    return 0;
}

extern "C" int uhpc_mesh_from_triangles(const char *what, const double *v, size_t nv,
                                        const int32_t *f, size_t nf, const uhpc_mesh_opts *o,
                                        uhpc_mesh *m)
{
    std::memset(m, 0, sizeof *m);
    std::snprintf(m->path, sizeof m->path, "%s", what);
    try {
        std::vector<P> pts(nv);
        for (std::size_t i = 0; i < nv; i++)
            pts[i] = P(v[3 * i], v[3 * i + 1], v[3 * i + 2]);
        Polys polys(nf);
        for (std::size_t t = 0; t < nf; t++) {
            for (int c = 0; c < 3; c++)
                if (f[3 * t + c] < 0)
                    return uhpc_error_set(UHPC_EFORMAT, "%s: face %zu has a negative index", what,
                                          t);
            polys[t] = {(std::size_t)f[3 * t], (std::size_t)f[3 * t + 1],
                        (std::size_t)f[3 * t + 2]};
        }
        int rc = check_and_build(what, pts, polys, o, m);
        if (rc)
            uhpc_mesh_free(m);
        else
            uhpc_mesh_finish(m);
        return rc;
    } catch (const std::exception &e) {
        uhpc_mesh_free(m);
        return uhpc_error_set(UHPC_EFORMAT, "%s: CGAL failed on this mesh: %s", what, e.what());
    } catch (...) {
        uhpc_mesh_free(m);
        return uhpc_error_set(UHPC_EINTERNAL, "%s: CGAL failed on this mesh", what);
    }
}

extern "C" void uhpc_mesh_free(uhpc_mesh *m)
{
    delete static_cast<Impl *>(m->impl);
    std::free(m->v);
    std::free(m->f);
    std::memset(m, 0, sizeof *m);
}

extern "C" int uhpc_mesh_contains(const uhpc_mesh *m, const double *pts, size_t n, uint8_t *inside)
{
    const Impl *im = static_cast<const Impl *>(m->impl);
    if (!im)
        return uhpc_error_set(UHPC_EINTERNAL, "%s: mesh has no search tree", m->path);
    try {
        const Side &side = *im->side;
        for (std::size_t i = 0; i < n; i++) {
            CGAL::Bounded_side b = side(P(pts[3 * i], pts[3 * i + 1], pts[3 * i + 2]));
            inside[i] = b != CGAL::ON_UNBOUNDED_SIDE;
        }
    } catch (const std::exception &e) {
        return uhpc_error_set(UHPC_EINTERNAL, "%s: point query failed: %s", m->path, e.what());
    }
    return 0;
}

// Intersection of two meshes under similarity maps without building new search trees: the
// triangles of a are mapped into b's own frame (Tb^-1 Ta) and tested against b's AABB tree;
// containment is then decided by one vertex of each inside the other (Side_of_triangle_mesh).
static bool surfaces_cross(const uhpc_mesh *a, const double M[12], const Impl *ib,
                           std::vector<P> &w)
{
    w.resize(a->nv);
    for (std::size_t i = 0; i < a->nv; i++) {
        double y[3];
        uhpc_affine_apply(M, a->v + 3 * i, y);
        w[i] = P(y[0], y[1], y[2]);
    }
    const CGAL::Bbox_3 bb = ib->tree->bbox();
    for (std::size_t t = 0; t < a->nf; t++) {
        const P &p = w[a->f[3 * t]], &q = w[a->f[3 * t + 1]], &r = w[a->f[3 * t + 2]];
        CGAL::Bbox_3 tb = p.bbox() + q.bbox() + r.bbox();
        if (!CGAL::do_overlap(tb, bb))
            continue;
        if (ib->tree->do_intersect(K::Triangle_3(p, q, r)))
            return true;
    }
    return false;
}

extern "C" int uhpc_mesh_do_intersect(const uhpc_mesh *a, const double Ta[12], const uhpc_mesh *b,
                                      const double Tb[12], int *result)
{
    const Impl *ia = static_cast<const Impl *>(a->impl), *ib = static_cast<const Impl *>(b->impl);
    if (!ia || !ib)
        return uhpc_error_set(UHPC_EINTERNAL, "intersection test on a mesh without search tree");
    double I[12] = {1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};
    double ia_inv[12], ib_inv[12], Mab[12], Mba[12];
    if (uhpc_affine_invert(Ta ? Ta : I, ia_inv) || uhpc_affine_invert(Tb ? Tb : I, ib_inv))
        return uhpc_error_set(UHPC_EINVAL, "intersection test: singular grain transform");
    uhpc_affine_compose(ib_inv, Ta ? Ta : I, Mab); // a's frame -> b's frame
    uhpc_affine_compose(ia_inv, Tb ? Tb : I, Mba);
    try {
        std::vector<P> w;
        bool hit = surfaces_cross(a, Mab, ib, w);
        if (!hit) {
            // no crossing surfaces: they intersect only if one lies inside the other
            hit = (*ib->side)(w[0]) != CGAL::ON_UNBOUNDED_SIDE;
            if (!hit) {
                double y[3];
                uhpc_affine_apply(Mba, b->v, y);
                hit = (*ia->side)(P(y[0], y[1], y[2])) != CGAL::ON_UNBOUNDED_SIDE;
            }
        }
        *result = hit;
    } catch (const std::exception &e) {
        return uhpc_error_set(UHPC_EINTERNAL, "%s / %s: intersection test failed: %s", a->path,
                              b->path, e.what());
    }
    return 0;
}
