// cgal_delaunay.cpp: the peer of `cogmesh-bench delaunay` for
// bench/delaunay.sh. Reads the same raw float64 point file, inserts the
// points into CGAL's Delaunay_triangulation_3 (or _2 with the argument 2)
// with the Exact_predicates_inexact_constructions_kernel through the range
// insert (which sorts spatially), and prints the same last line.
//   cgal-delaunay FILE [2]
#include <CGAL/Delaunay_triangulation_2.h>
#include <CGAL/Delaunay_triangulation_3.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <vector>

typedef CGAL::Exact_predicates_inexact_constructions_kernel K;

static double cpu_now()
{
    timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static bool read_points(const char *path, int dim, std::vector<double> &v)
{
    FILE *f = std::fopen(path, "rb");
    if (!f)
        return false;
    std::fseek(f, 0, SEEK_END);
    long size = std::ftell(f);
    std::fseek(f, 0, SEEK_SET);
    if (size <= 0 || size % (long)(dim * sizeof(double))) {
        std::fclose(f);
        return false;
    }
    v.resize((size_t)size / sizeof(double));
    bool ok = std::fread(v.data(), sizeof(double), v.size(), f) == v.size();
    std::fclose(f);
    return ok;
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        std::fprintf(stderr, "usage: cgal-delaunay FILE [2]\n");
        return 2;
    }
    int dim = (argc > 2 && std::strcmp(argv[2], "2") == 0) ? 2 : 3;
    std::vector<double> v;
    if (!read_points(argv[1], dim, v)) {
        std::fprintf(stderr, "%s: cannot read float64 points\n", argv[1]);
        return 1;
    }
    size_t n = v.size() / dim;
    typedef std::chrono::steady_clock clock;
    if (dim == 3) {
        std::vector<K::Point_3> pts;
        pts.reserve(n);
        for (size_t i = 0; i < n; i++)
            pts.emplace_back(v[3 * i], v[3 * i + 1], v[3 * i + 2]);
        std::vector<double>().swap(v);
        auto t0 = clock::now();
        double c0 = cpu_now();
        CGAL::Delaunay_triangulation_3<K> dt;
        dt.insert(pts.begin(), pts.end());
        auto t1 = clock::now();
        double c1 = cpu_now();
        std::printf("points=%zu tets=%zu seconds=%.4f cpu=%.4f\n", n,
                    (size_t)dt.number_of_finite_cells(),
                    std::chrono::duration<double>(t1 - t0).count(), c1 - c0);
    } else {
        std::vector<K::Point_2> pts;
        pts.reserve(n);
        for (size_t i = 0; i < n; i++)
            pts.emplace_back(v[2 * i], v[2 * i + 1]);
        std::vector<double>().swap(v);
        auto t0 = clock::now();
        double c0 = cpu_now();
        CGAL::Delaunay_triangulation_2<K> dt;
        dt.insert(pts.begin(), pts.end());
        auto t1 = clock::now();
        double c1 = cpu_now();
        std::printf("points=%zu triangles=%zu seconds=%.4f cpu=%.4f\n", n,
                    (size_t)dt.number_of_faces(),
                    std::chrono::duration<double>(t1 - t0).count(), c1 - c0);
    }
    return 0;
}
