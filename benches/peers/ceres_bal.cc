// Peer harness, native Ceres side ("cxx" formulation): Ceres's own BAL setup in C++.
//
//   ceres_bal_cxx FILE [--threads N] [--linear-solver sparse-schur|dense-schur]
//                      [--function-tolerance 1e-6] [--gradient-tolerance 1e-10]
//                      [--parameter-tolerance 1e-8] [--max-iterations 100]
//                      [--json] [--write-final PATH]
//
// The model is ceres-solver's examples/snavely_reprojection_error.h (SnavelyReprojectionError,
// 9-parameter camera: angle-axis (free in R^3), t, f, k1, k2; 3-parameter point; autodiff),
// plus the behind-camera rule shared with `orient bal`: where -P.z < DBL_EPSILON
// (P = R X + t in BAL's frame) both residuals are set to zero, a constant, so their Jacobian
// rows are zero too; decided again at every evaluation. Points are eliminated (Ceres's
// automatic ordering picks them), Schur structure 2,3,9; nothing is held constant.
// Built by bal_vs_ceres.sh against Debian's libceres-dev (Ceres 2.1.0 on Debian 12):
//   g++ -O3 -DNDEBUG -std=c++17 -I/usr/include/eigen3 ceres_bal.cc -lceres -lglog
// Prints one JSON object (--json) with the same keys as ceres_bal.py.
// --write-final PATH writes the solved cameras (9 per line) and then points (3 per line).

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <cfloat>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;

struct SnavelyBehindZero {
  SnavelyBehindZero(double x, double y) : observed_x(x), observed_y(y) {}

  template <typename T>
  bool operator()(const T* const camera, const T* const point, T* residuals) const {
    T p[3];
    ceres::AngleAxisRotatePoint(camera, point, p);
    p[0] += camera[3];
    p[1] += camera[4];
    p[2] += camera[5];
    // Jet comparison looks at the value only; the zeros are constants (zero derivative).
    if (-p[2] < T(DBL_EPSILON)) {
      residuals[0] = T(0.0);
      residuals[1] = T(0.0);
      return true;
    }
    const T xp = -p[0] / p[2];
    const T yp = -p[1] / p[2];
    const T& l1 = camera[7];
    const T& l2 = camera[8];
    const T r2 = xp * xp + yp * yp;
    const T distortion = 1.0 + r2 * (l1 + l2 * r2);
    const T& focal = camera[6];
    residuals[0] = focal * distortion * xp - observed_x;
    residuals[1] = focal * distortion * yp - observed_y;
    return true;
  }

  double observed_x;
  double observed_y;
};

struct Bal {
  int num_cameras = 0, num_points = 0, num_observations = 0;
  std::vector<int> cam, pt;
  std::vector<double> obs, params;  // params: cameras (9 each) then points (3 each)
  double* camera(int i) { return params.data() + 9 * i; }
  double* point(int i) { return params.data() + 9 * num_cameras + 3 * i; }
};

bool ReadBal(const char* path, Bal* b, std::string* err) {
  FILE* f = std::fopen(path, "rb");
  if (!f) {
    *err = std::string("cannot open ") + path;
    return false;
  }
  std::fseek(f, 0, SEEK_END);
  const long n = std::ftell(f);
  std::fseek(f, 0, SEEK_SET);
  std::string buf(static_cast<size_t>(n), '\0');
  const size_t got = std::fread(&buf[0], 1, buf.size(), f);
  std::fclose(f);
  buf.resize(got);
  const char* s = buf.c_str();
  char* e = nullptr;
  auto next_long = [&](long* v) {
    *v = std::strtol(s, &e, 10);
    if (e == s) return false;
    s = e;
    return true;
  };
  auto next_double = [&](double* v) {
    *v = std::strtod(s, &e);
    if (e == s) return false;
    s = e;
    return true;
  };
  long nc, np, no;
  if (!next_long(&nc) || !next_long(&np) || !next_long(&no) || nc < 0 || np < 0 || no < 0) {
    *err = "bad header";
    return false;
  }
  b->num_cameras = static_cast<int>(nc);
  b->num_points = static_cast<int>(np);
  b->num_observations = static_cast<int>(no);
  b->cam.resize(no);
  b->pt.resize(no);
  b->obs.resize(2 * no);
  for (long i = 0; i < no; ++i) {
    long c, p;
    if (!next_long(&c) || !next_long(&p) || !next_double(&b->obs[2 * i]) ||
        !next_double(&b->obs[2 * i + 1])) {
      *err = "truncated observations";
      return false;
    }
    if (c < 0 || c >= nc || p < 0 || p >= np) {
      *err = "observation index out of range";
      return false;
    }
    b->cam[i] = static_cast<int>(c);
    b->pt[i] = static_cast<int>(p);
  }
  b->params.resize(9 * nc + 3 * np);
  for (double& v : b->params) {
    if (!next_double(&v)) {
      *err = "truncated parameters";
      return false;
    }
  }
  return true;
}

std::string JsonString(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      o += '\\';
      o += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char tmp[8];
      std::snprintf(tmp, sizeof tmp, "\\u%04x", c);
      o += tmp;
    } else {
      o += c;
    }
  }
  return o + "\"";
}

std::string Num(double v) {
  if (!std::isfinite(v)) return "null";
  char tmp[64];
  std::snprintf(tmp, sizeof tmp, "%.17g", v);
  return tmp;
}

int Usage() {
  std::fprintf(stderr,
               "usage: ceres_bal_cxx FILE [--threads N] [--linear-solver sparse-schur|dense-schur]\n"
               "       [--function-tolerance X] [--gradient-tolerance X] [--parameter-tolerance X]\n"
               "       [--max-iterations N] [--json] [--write-final PATH]\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  const auto t0 = Clock::now();
  if (argc < 2) return Usage();
  const char* file = argv[1];
  int threads = 1;
  std::string linear_solver = "sparse-schur";
  double ftol = 1e-6, gtol = 1e-10, ptol = 1e-8;
  int max_iterations = 100;
  bool json = false;
  std::string write_final;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    auto val = [&]() -> const char* {
      if (i + 1 >= argc) {
        std::exit(Usage());
      }
      return argv[++i];
    };
    if (a == "--threads") threads = std::atoi(val());
    else if (a == "--linear-solver") linear_solver = val();
    else if (a == "--function-tolerance") ftol = std::atof(val());
    else if (a == "--gradient-tolerance") gtol = std::atof(val());
    else if (a == "--parameter-tolerance") ptol = std::atof(val());
    else if (a == "--max-iterations") max_iterations = std::atoi(val());
    else if (a == "--json") json = true;
    else if (a == "--write-final") write_final = val();
    else if (a == "--formulation") val();  // accepted for symmetry with ceres_bal.py
    else return Usage();
  }
  if (threads < 1 || (linear_solver != "sparse-schur" && linear_solver != "dense-schur"))
    return Usage();

  Bal bal;
  std::string err;
  if (!ReadBal(file, &bal, &err)) {
    std::fprintf(stderr, "%s: %s\n", file, err.c_str());
    return 2;
  }
  const auto t_read = Clock::now();

  ceres::Problem problem;
  for (int i = 0; i < bal.num_observations; ++i) {
    ceres::CostFunction* cost =
        new ceres::AutoDiffCostFunction<SnavelyBehindZero, 2, 9, 3>(
            new SnavelyBehindZero(bal.obs[2 * i], bal.obs[2 * i + 1]));
    problem.AddResidualBlock(cost, nullptr, bal.camera(bal.cam[i]), bal.point(bal.pt[i]));
  }

  ceres::Solver::Options o;
  o.minimizer_type = ceres::TRUST_REGION;
  o.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  o.linear_solver_type =
      linear_solver == "sparse-schur" ? ceres::SPARSE_SCHUR : ceres::DENSE_SCHUR;
  o.num_threads = threads;
  o.function_tolerance = ftol;
  o.gradient_tolerance = gtol;
  o.parameter_tolerance = ptol;
  o.max_num_iterations = max_iterations;
  o.initial_trust_region_radius = 1e4;
  o.max_trust_region_radius = 1e16;
  o.min_lm_diagonal = 1e-6;
  o.max_lm_diagonal = 1e32;
  o.min_relative_decrease = 1e-3;
  o.jacobi_scaling = true;
  o.use_nonmonotonic_steps = false;
  o.use_inner_iterations = false;
  o.minimizer_progress_to_stdout = false;
  o.logging_type = ceres::SILENT;
  std::string why;
  if (!o.IsValid(&why)) {
    std::fprintf(stderr, "invalid options: %s\n", why.c_str());
    return 2;
  }
  const auto t_setup = Clock::now();
  ceres::Solver::Summary s;
  ceres::Solve(o, &problem, &s);
  const auto t_end = Clock::now();
  auto secs = [](Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double>(b - a).count();
  };

  if (!write_final.empty()) {
    std::ofstream out(write_final);
    out << std::setprecision(17);
    for (int c = 0; c < bal.num_cameras; ++c) {
      for (int k = 0; k < 9; ++k) out << bal.camera(c)[k] << (k == 8 ? '\n' : ' ');
    }
    for (int p = 0; p < bal.num_points; ++p) {
      for (int k = 0; k < 3; ++k) out << bal.point(p)[k] << (k == 2 ? '\n' : ' ');
    }
  }

  const char* term = "FAILURE";
  switch (s.termination_type) {
    case ceres::CONVERGENCE: term = "CONVERGENCE"; break;
    case ceres::NO_CONVERGENCE: term = "NO_CONVERGENCE"; break;
    case ceres::FAILURE: term = "FAILURE"; break;
    case ceres::USER_SUCCESS: term = "USER_SUCCESS"; break;
    case ceres::USER_FAILURE: term = "USER_FAILURE"; break;
  }
  std::string reason = "null";
  const std::pair<const char*, const char*> reasons[] = {
      {"Function tolerance", "function_tolerance"},
      {"Gradient tolerance", "gradient_tolerance"},
      {"Parameter tolerance", "parameter_tolerance"},
      {"Maximum number of iterations", "max_iterations"}};
  for (const auto& r : reasons) {
    if (s.message.rfind(r.first, 0) == 0) reason = JsonString(r.second);
  }
  const std::string lsu = ceres::LinearSolverTypeToString(s.linear_solver_type_used);
  std::ostringstream j;
  j << "{\"solver\": \"ceres\", \"formulation\": \"cxx\", \"version\": "
    << JsonString(std::string("ceres ") + CERES_VERSION_STRING + " (system library), C++")
    << ", \"file\": " << JsonString(file)
    << ", \"initial_cost\": " << Num(s.initial_cost) << ", \"final_cost\": " << Num(s.final_cost)
    << ", \"iterations\": " << s.num_successful_steps + s.num_unsuccessful_steps
    << ", \"successful_iterations\": " << s.num_successful_steps
    << ", \"termination\": \"" << term << "\", \"termination_reason\": " << reason
    << ", \"message\": " << JsonString(s.message)
    << ", \"wall_seconds\": " << Num(secs(t0, t_end))
    << ", \"solve_seconds\": " << Num(s.total_time_in_seconds)
    << ", \"read_seconds\": " << Num(secs(t0, t_read))
    << ", \"setup_seconds\": " << Num(secs(t_read, t_setup))
    << ", \"preprocessor_seconds\": " << Num(s.preprocessor_time_in_seconds)
    << ", \"linear_solver_seconds\": " << Num(s.linear_solver_time_in_seconds)
    << ", \"residual_evaluation_seconds\": " << Num(s.residual_evaluation_time_in_seconds)
    << ", \"jacobian_evaluation_seconds\": " << Num(s.jacobian_evaluation_time_in_seconds)
    << ", \"num_linear_solves\": " << s.num_linear_solves
    << ", \"num_residual_evaluations\": " << s.num_residual_evaluations
    << ", \"num_jacobian_evaluations\": " << s.num_jacobian_evaluations
    << ", \"threads\": " << s.num_threads_used << ", \"linear_solver\": " << JsonString(lsu)
    << ", \"schur_structure\": " << JsonString(s.schur_structure_used)
    << ", \"num_residuals\": " << s.num_residuals
    << ", \"num_parameters\": " << s.num_effective_parameters << "}";
  if (json) {
    std::cout << j.str() << std::endl;
  } else {
    std::cout << s.FullReport() << "\n" << j.str() << std::endl;
  }
  return (s.termination_type == ceres::CONVERGENCE ||
          s.termination_type == ceres::NO_CONVERGENCE)
             ? 0
             : 1;
}
