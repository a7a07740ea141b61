// aggfab flow deck: the permeability of a voxel geometry with Palabos, under MPI.
//
// Written by aggfab (`aggfab flow PACKING.json --palabos-deck DIR`) to run the very lattice
// aggfab's own solver runs, so the two can be compared on identical geometry. Usage:
//     mpirun -np N ./permeability params.txt
// params.txt holds `key value` lines (see the deck's README.txt). geometry.dat holds one
// integer per cell, x slowest and z fastest: 0 fluid, 1 solid next to fluid (bounce-back),
// 2 solid interior (no dynamics). Flow runs along x between two open faces held at fixed
// densities; the faces y = 0, ny-1, z = 0, nz-1 are solid.
//
// What it measures is defined exactly as in aggfab (src/flow/lbm/measure.rs):
//   k = nu * (sum of rho*u_x over the sample planes / planes / open cells) / G,
//   G = c_s^2 (mean fluid density on the plane before the sample - on the plane after) / L,
// and it stops on the same flux test (src/flow/lbm/solver.rs, FluxMonitor): every
// `check_every` steps the total x-velocity J is recorded; with three values the residual is
// |dJ2| / (1 - r) / |J| (r = dJ2/dJ1 when the changes shrink with one sign, |dJ2|/|J| when
// they change sign, infinite when they grow); converged at two residuals below the tolerance.

#include "palabos3D.h"
#include "palabos3D.hh"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <vector>

using namespace plb;

typedef double T;
#define DESCRIPTOR descriptors::D3Q19Descriptor

namespace {

// `key value` lines; '#' starts a comment.
class Params {
public:
    explicit Params(const std::string& path) {
        std::ifstream in(path.c_str());
        if (!in) {
            pcout << "error: cannot read " << path << std::endl;
            std::exit(2);
        }
        std::string line;
        while (std::getline(in, line)) {
            std::string::size_type hash = line.find('#');
            if (hash != std::string::npos) line = line.substr(0, hash);
            std::istringstream words(line);
            std::string key, value;
            if (words >> key >> value) values[key] = value;
        }
    }
    std::string text(const std::string& key) const {
        std::map<std::string, std::string>::const_iterator it = values.find(key);
        if (it == values.end()) {
            pcout << "error: params.txt has no '" << key << "'" << std::endl;
            std::exit(2);
        }
        return it->second;
    }
    T real(const std::string& key) const { return std::atof(text(key).c_str()); }
    plint integer(const std::string& key) const { return std::atol(text(key).c_str()); }

private:
    std::map<std::string, std::string> values;
};

// Rest state on a linear density profile along x, from rhoIn at x = 0 to rhoOut at nx-1.
class LinearDensity {
public:
    LinearDensity(T rhoIn_, T rhoOut_, plint nx_) : rhoIn(rhoIn_), rhoOut(rhoOut_), nx(nx_) {}
    void operator()(plint iX, plint, plint, T& rho, Array<T, 3>& u) const {
        u.resetToZero();
        T t = nx > 1 ? (T)iX / (T)(nx - 1) : (T)0;
        rho = rhoIn + (rhoOut - rhoIn) * t;
    }

private:
    T rhoIn, rhoOut;
    plint nx;
};

// The residual of aggfab's flux test on the recorded history.
T fluxResidual(const std::vector<T>& h) {
    const T inf = std::numeric_limits<T>::infinity();
    if (h.size() < 3) return inf;
    T j1 = h[h.size() - 3], j2 = h[h.size() - 2], j3 = h[h.size() - 1];
    if (j3 == 0 || !std::isfinite(j3)) return inf;
    T d1 = j2 - j1, d2 = j3 - j2;
    if (d2 == 0) return 0;
    if (d1 * d2 < 0) return std::fabs(d2 / j3);
    T r = d2 / d1;
    if (r >= 1) return inf;
    return std::fabs(d2 / (1 - r) / j3);
}

Box3D plane(plint x, plint ny, plint nz) { return Box3D(x, x, 0, ny - 1, 0, nz - 1); }

}  // namespace

int main(int argc, char** argv) {
    plbInit(&argc, &argv);
    if (argc != 2) {
        pcout << "usage: mpirun -np N " << argv[0] << " params.txt" << std::endl;
        return 2;
    }
    Params p(argv[1]);
    const plint nx = p.integer("nx"), ny = p.integer("ny"), nz = p.integer("nz");
    const std::string collision = p.text("collision");
    const T omega = p.real("omega");
    const T dp = p.real("dp");
    const T tolerance = p.real("tolerance");
    const plint maxIterations = p.integer("max_iterations");
    const plint checkEvery = p.integer("check_every");
    const plint xs = p.integer("sample_start"), xe = p.integer("sample_end");
    const T openCells = p.real("open_cells");
    const std::string outDir = p.text("out_dir");
    global::directories().setOutputDir(outDir + "/");

    const T nu = ((T)1 / omega - (T)0.5) / DESCRIPTOR<T>::invCs2;
    Dynamics<T, DESCRIPTOR>* bulk = 0;
    if (collision == "trt") {
        bulk = new TRTdynamics<T, DESCRIPTOR>(omega);
    } else if (collision == "bgk") {
        bulk = new BGKdynamics<T, DESCRIPTOR>(omega);
    } else {
        pcout << "error: collision must be trt or bgk, not " << collision << std::endl;
        return 2;
    }
    MultiBlockLattice3D<T, DESCRIPTOR> lattice(nx, ny, nz, bulk);
    lattice.periodicity().toggleAll(false);

    MultiScalarField3D<int> geometry(nx, ny, nz);
    {
        plb_ifstream in(p.text("geometry").c_str());
        if (!in.is_open()) {
            pcout << "error: cannot read the geometry " << p.text("geometry") << std::endl;
            return 2;
        }
        in >> geometry;
    }

    // Open faces at fixed density, then the solid: bounce-back next to the fluid, nothing inside.
    const T rhoIn = (T)1 + (T)0.5 * dp * DESCRIPTOR<T>::invCs2;
    const T rhoOut = (T)1 - (T)0.5 * dp * DESCRIPTOR<T>::invCs2;
    OnLatticeBoundaryCondition3D<T, DESCRIPTOR>* bc = createLocalBoundaryCondition3D<T, DESCRIPTOR>();
    Box3D inlet(0, 0, 1, ny - 2, 1, nz - 2), outlet(nx - 1, nx - 1, 1, ny - 2, 1, nz - 2);
    bc->addPressureBoundary0N(inlet, lattice);
    bc->addPressureBoundary0P(outlet, lattice);
    setBoundaryDensity(lattice, inlet, rhoIn);
    setBoundaryDensity(lattice, outlet, rhoOut);
    defineDynamics(lattice, geometry, new BounceBack<T, DESCRIPTOR>(), 1);
    defineDynamics(lattice, geometry, new NoDynamics<T, DESCRIPTOR>(), 2);
    initializeAtEquilibrium(lattice, lattice.getBoundingBox(), LinearDensity(rhoIn, rhoOut, nx));
    lattice.initialize();
    delete bc;

    pcout << "aggfab deck: " << nx << " x " << ny << " x " << nz << " cells, " << collision << " omega "
          << omega << ", nu " << nu << ", dp " << dp << ", " << global::mpi().getSize() << " ranks" << std::endl;

    std::vector<T> history;
    T residual = std::numeric_limits<T>::infinity();
    int below = 0;
    bool converged = false;
    plint iteration = 0;
    global::timer("loop").start();
    while (iteration < maxIterations) {
        lattice.collideAndStream();
        ++iteration;
        if (iteration % checkEvery == 0) {
            T flux = computeSum(*computeVelocityComponent(lattice, lattice.getBoundingBox(), 0));
            history.push_back(flux);
            residual = fluxResidual(history);
            below = residual < tolerance ? below + 1 : 0;
            pcout << "iteration " << iteration << " flux " << flux << " residual " << residual << std::endl;
            if (!std::isfinite(flux)) break;
            if (below >= 2) {
                converged = true;
                break;
            }
        }
    }
    const T loopSeconds = global::timer("loop").stop();

    // Measurements, exactly as aggfab defines them.
    std::auto_ptr<MultiScalarField3D<T> > rho = computeDensity(lattice);
    std::auto_ptr<MultiScalarField3D<T> > ux = computeVelocityComponent(lattice, 0);
    std::auto_ptr<MultiScalarField3D<T> > jx = multiply(*rho, *ux);
    std::auto_ptr<MultiScalarField3D<T> > speed = computeVelocityNorm(lattice);
    const Box3D sample(xs, xe - 1, 0, ny - 1, 0, nz - 1);
    std::vector<T> planeFlux;
    T fluxSum = 0;
    for (plint x = xs; x < xe; ++x) {
        T f = computeSum(*jx, plane(x, ny, nz));
        planeFlux.push_back(f);
        fluxSum += f;
    }
    const T meanFlux = fluxSum / (T)(xe - xs);
    T spread = 0;
    for (size_t i = 0; i < planeFlux.size(); ++i) spread = std::max(spread, std::fabs((planeFlux[i] - meanFlux) / meanFlux));
    const plint before = xs >= 1 ? xs - 1 : xs;
    const plint after = xe < nx ? xe : xe - 1;
    const T rhoBefore = computeAverage(*rho, geometry, 0, plane(before, ny, nz));
    const T rhoAfter = computeAverage(*rho, geometry, 0, plane(after, ny, nz));
    const T dpMeasured = (rhoBefore - rhoAfter) / DESCRIPTOR<T>::invCs2;
    const T length = (T)(after - before);
    const T gradient = dpMeasured / length;
    const T rhoSample = computeAverage(*rho, geometry, 0, sample);
    const T superficial = meanFlux / openCells;
    const T k = nu * superficial / gradient;
    const T meanUx = computeAverage(*ux, geometry, 0, sample);
    const T meanSpeed = computeAverage(*speed, geometry, 0, sample);
    const T maxSpeed = computeMax(*speed);

    // The speed on the middle z-plane, for aggfab's picture (x slowest, y fastest).
    {
        plb_ofstream mid((outDir + "/speed_midplane.dat").c_str());
        mid << *computeVelocityNorm(lattice, Box3D(0, nx - 1, 0, ny - 1, nz / 2, nz / 2));
    }
    if (global::mpi().isMainProcessor()) {
        std::ofstream r((outDir + "/result.json").c_str());
        r << std::setprecision(17);
        r << "{\n"
          << "  \"solver\": \"palabos 1.5\",\n"
          << "  \"ranks\": " << global::mpi().getSize() << ",\n"
          << "  \"collision\": \"" << collision << "\",\n"
          << "  \"omega\": " << omega << ",\n"
          << "  \"viscosity\": " << nu << ",\n"
          << "  \"converged\": " << (converged ? "true" : "false") << ",\n"
          << "  \"iterations\": " << iteration << ",\n"
          << "  \"residual\": " << (std::isfinite(residual) ? residual : 1e300) << ",\n"
          << "  \"loop_s\": " << loopSeconds << ",\n"
          << "  \"cells\": " << nx * ny * nz << ",\n"
          << "  \"k_lattice\": " << k << ",\n"
          << "  \"superficial\": " << superficial / rhoSample << ",\n"
          << "  \"mass_flux\": " << superficial << ",\n"
          << "  \"interstitial\": " << meanUx << ",\n"
          << "  \"mean_speed\": " << meanSpeed << ",\n"
          << "  \"gradient\": " << gradient << ",\n"
          << "  \"dp\": " << dpMeasured << ",\n"
          << "  \"length_cells\": " << length << ",\n"
          << "  \"plane_flux_spread\": " << spread << ",\n"
          << "  \"max_speed\": " << maxSpeed << ",\n"
          // The face densities are the extremes of a pressure-driven steady flow.
          << "  \"max_density_deviation\": " << std::fabs(rhoIn - 1) << "\n"
          << "}\n";
    }
    pcout << "k_lattice " << k << " after " << iteration << " iterations, " << loopSeconds << " s"
          << (converged ? "" : " (NOT converged)") << std::endl;
    return converged ? 0 : 3;
}
