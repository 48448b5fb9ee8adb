// bind_batch.cpp — `run(...)` for every estimator: the arguments of `step` with a leading axis of
// N samples, the loop in C++ with the GIL released. Each sample calls the same `step` as the
// per-sample binding, so the results are bit-identical to N calls of `step`. An argument of the
// wrong shape or type (bools, complex numbers, a `dropped` that is not booleans or 0/1) raises
// deltaest.Error naming it before any sample, the estimator unchanged. A sample whose step fails
// stops the run with deltaest.Error naming its index; the estimator is then left as it was after
// the last good sample (a failed step changes nothing). Attached to the classes that
// bind_estimation.cpp and bind_observers.cpp register, so it must run after them.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <Eigen/Cholesky>

#include "convert.hpp"
#include "errors.hpp"
#include "deltaest/estimation/akf.hpp"
#include "deltaest/estimation/akf_decoupled.hpp"
#include "deltaest/estimation/amb.hpp"
#include "deltaest/estimation/eso.hpp"
#include "deltaest/estimation/lfdm.hpp"
#include "deltaest/estimation/model_aided_akf.hpp"
#include "deltaest/estimation/momentum_observer.hpp"
#include "deltaest/format.hpp"

namespace deltaest::python {

namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;
using BoolArray = py::array_t<bool, py::array::c_style | py::array::forcecast>;

/// `obj` as a C-contiguous float64 array of shape (n, cols), or (n, cols, cols) for `square`,
/// n taken from the first one (n < 0); deltaest.Error naming `name` otherwise (to_array's
/// refusals: bools, complex numbers, strings, what is not numbers at all; then the shape).
Array batch(const py::handle& obj, const char* name, py::ssize_t cols, py::ssize_t& n,
            bool square = false) {
  const Array arr = to_array(obj, name);
  if (arr.ndim() != (square ? 3 : 2) || arr.shape(1) != cols ||
      (square && arr.shape(2) != cols) || (n >= 0 && arr.shape(0) != n)) {
    const std::string c = std::to_string(cols);
    raise_error(std::string(name) + " must have shape (" +
                    (n >= 0 ? std::to_string(n) : std::string("N")) + ", " + c +
                    (square ? ", " + c : std::string()) + "), got " + shape_of(arr),
                name);
  }
  n = arr.shape(0);
  return arr;
}

/// `dropped` as n flags: a bool array (or list), or integers that are all 0 or 1; deltaest.Error
/// naming `dropped` otherwise, with the first entry at fault (a float, 2, ...).
BoolArray dropped_flags(const py::handle& obj, py::ssize_t n) {
  const std::string what = "dropped must be n = " + std::to_string(n) +
                           " booleans (or the integers 0 and 1), one per sample";
  py::array arr;
  try {
    arr = py::array::ensure(obj);
  } catch (const py::error_already_set&) {
    arr = py::array();
  }
  if (!arr) raise_error(what + ", got " + repr_of(obj), "dropped");
  if (arr.ndim() != 1 || arr.shape(0) != n) {
    raise_error(what + ", got shape " + shape_of(arr), "dropped");
  }
  const char kind = arr.dtype().kind();
  if (kind == 'b') return BoolArray::ensure(arr);
  if (kind == 'i' || kind == 'u') {  // all 0 or 1, by NumPy (no Python loop over a long run)
    const py::module_ np = py::module_::import("numpy");
    const py::object ok = np.attr("logical_or")(arr.attr("__eq__")(0), arr.attr("__eq__")(1));
    if (ok.attr("all")().cast<bool>()) return BoolArray::ensure(arr);
  }
  // Another dtype (float, object, ...) is refused too, naming the first entry that is not 0
  // or 1 where there is one.
  const py::list items = arr.attr("tolist")();
  std::string at;
  for (py::ssize_t k = 0; k < n && at.empty(); ++k) {
    const py::object v = items[static_cast<std::size_t>(k)];
    if (!v.equal(py::int_(0)) && !v.equal(py::int_(1))) {
      at = " with dropped[" + std::to_string(k) + "] = " + repr_of(v);
    }
  }
  raise_error(what + ", got dtype " + std::string(py::str(arr.dtype())) + at, "dropped");
}

Array empty(py::ssize_t n, py::ssize_t cols) {
  return cols == 0 ? Array(n) : Array({n, cols});
}

/// Raises deltaest.Error for the sample that failed, after the GIL is back.
void check_sample(const std::string& what, py::ssize_t failed, Status status) {
  if (failed < 0) return;
  raise_error(what + ": sample " + std::to_string(failed) + ": " + to_string(status) +
                  (failed == 0 ? std::string("; the estimator is left as before the run")
                               : "; the estimator is left as after sample " +
                                     std::to_string(failed - 1)),
              "sample " + std::to_string(failed), status);
}

template <int N>
Eigen::Map<const Eigen::Matrix<double, N, 1>> row(const double* base, py::ssize_t k) {
  return Eigen::Map<const Eigen::Matrix<double, N, 1>>(base + k * N);
}

/// `step(k)` for k = 0..n−1 with the GIL released, `estimate()` of each good sample into row k
/// of `out` (n×3); stops at the first sample whose status is not kOk and returns its index (−1
/// when all succeeded), with that status in `status`.
template <typename Step, typename Estimate>
py::ssize_t run_samples(py::ssize_t n, double* out, Status& status, Step step, Estimate estimate) {
  py::gil_scoped_release release;
  for (py::ssize_t k = 0; k < n; ++k) {
    status = step(k);
    if (status != Status::kOk) return k;
    using Value = std::decay_t<decltype(estimate())>;
    Eigen::Map<Value>(out + k * Value::RowsAtCompileTime) = estimate();
  }
  return -1;
}

/// A docstring built at run time, kept alive for the module's lifetime.
const char* keep_doc(std::string s) {
  static std::vector<std::unique_ptr<std::string>> kept;
  kept.push_back(std::make_unique<std::string>(std::move(s)));
  return kept.back()->c_str();
}

template <typename Filter>
void def_akf_run(py::handle cls_handle, const char* name) {
  // The sizes of this filter's joint count (the Delta's: 3, 9, 6).
  constexpr int kJoints = Filter::kJointCount, kStates = Filter::kStateCount,
                kMeasurements = Filter::kMeasurementCount;
  using JVec = typename Filter::JVec;
  using SVec = typename Filter::SVec;
  using SMat = typename Filter::SMat;
  using MVec = typename Filter::MVec;
  using MMat = Eigen::Matrix<double, kMeasurements, kMeasurements>;
  auto cls = py::reinterpret_borrow<py::class_<Filter>>(cls_handle);
  const std::string what = std::string(name) + ".run";
  const std::string J = std::to_string(kJoints), S = std::to_string(kStates),
                    M = std::to_string(kMeasurements);
  cls.def(
      "run",
      [what](Filter& f, const py::object& z, const py::object& u, const py::object& dropped,
             bool state, bool innovations, const py::object& truth) -> py::object {
        py::ssize_t n = -1;
        const Array za = batch(z, "z", kMeasurements, n);
        const Array ua = batch(u, "u", kJoints, n);
        const bool has_dropped = !dropped.is_none(), has_truth = !truth.is_none();
        BoolArray da;  // (a default-constructed array is an empty one, not a null handle)
        if (has_dropped) da = dropped_flags(dropped, n);
        Array ta;
        if (has_truth) ta = batch(truth, "truth", kStates, n);
        Array zeta = empty(n, kJoints), x, p_diag, innov, nis, nees;
        if (state) {
          x = empty(n, kStates);
          p_diag = empty(n, kStates);
        }
        if (innovations) {
          innov = empty(n, kMeasurements);
          nis = empty(n, 0);
        }
        if (has_truth) nees = empty(n, 0);

        const double* zp = za.data();
        const double* up = ua.data();
        const bool* dp = has_dropped ? da.data() : nullptr;
        const double* tp = has_truth ? ta.data() : nullptr;
        double* out = zeta.mutable_data();
        double* xp = state ? x.mutable_data() : nullptr;
        double* pp = state ? p_diag.mutable_data() : nullptr;
        double* ip = innovations ? innov.mutable_data() : nullptr;
        double* sp = innovations ? nis.mutable_data() : nullptr;
        double* ep = has_truth ? nees.mutable_data() : nullptr;
        constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
        py::ssize_t failed = -1;
        Status status = Status::kOk;
        {
          py::gil_scoped_release release;
          for (py::ssize_t k = 0; k < n; ++k) {
            const JVec uk = row<kJoints>(up, k);
            const bool drop = dp != nullptr && dp[k];
            if (innovations) {
              // The innovation and its predicted covariance S = H P⁻ Hᵀ + R(k−1) from the
              // filter's own prediction, on a copy (R(k−1): the R carried into the step).
              Filter pred = f;
              double* ik = ip + k * kMeasurements;
              if (drop || pred.predict(uk) != Status::kOk) {
                for (int i = 0; i < kMeasurements; ++i) ik[i] = kNaN;
                sp[k] = kNaN;
              } else {
                const MVec e = row<kMeasurements>(zp, k) - pred.x().template head<kMeasurements>();
                MMat S = pred.P().template topLeftCorner<kMeasurements, kMeasurements>();
                S.diagonal() += f.r_diag();
                const Eigen::LDLT<MMat> ldlt(S);
                for (int i = 0; i < kMeasurements; ++i) ik[i] = e(i);
                sp[k] = ldlt.info() == Eigen::Success ? e.dot(ldlt.solve(e)) : kNaN;
              }
            }
            status = drop ? f.predict(uk) : f.step(row<kMeasurements>(zp, k), uk);
            if (status != Status::kOk) {
              failed = k;
              break;
            }
            Eigen::Map<JVec>(out + k * kJoints) = f.estimate();
            if (state) {
              Eigen::Map<SVec>(xp + k * kStates) = f.x();
              Eigen::Map<SVec>(pp + k * kStates) = f.P().diagonal();
            }
            if (tp != nullptr) {
              // NEES over the entries of the truth that are known (NaN = unknown): the other
              // rows and columns of P become the identity and their error 0.
              SVec dx = SVec::Zero();
              SMat P = f.P();
              int dof = 0;
              for (int i = 0; i < kStates; ++i) {
                const double truth_i = tp[k * kStates + i];
                if (truth_i == truth_i) {
                  dx(i) = truth_i - f.x()(i);
                  ++dof;
                } else {
                  P.row(i).setZero();
                  P.col(i).setZero();
                  P(i, i) = 1.0;
                }
              }
              const Eigen::LDLT<SMat> ldlt(P);
              ep[k] = dof > 0 && ldlt.info() == Eigen::Success ? dx.dot(ldlt.solve(dx)) : kNaN;
            }
          }
        }
        check_sample(what, failed, status);
        if (!state && !innovations && !has_truth) return std::move(zeta);
        py::dict result;
        result["zeta_hat"] = zeta;
        if (state) {
          result["x"] = x;
          result["p_diag"] = p_diag;
        }
        if (innovations) {
          result["innovation"] = innov;
          result["nis"] = nis;
        }
        if (has_truth) result["nees"] = nees;
        return std::move(result);
      },
      py::arg("z"), py::arg("u"), py::arg("dropped") = py::none(), py::kw_only(),
      py::arg("state") = false, py::arg("innovations") = false, py::arg("truth") = py::none(),
      keep_doc(
          "N samples in one call, the loop in C++ with the GIL released; bit-identical to N "
          "calls of step (or of predict where dropped[k] is True). z: (N, " + M +
          ") [rad, rad/s]; u: (N, " + J + ") [N m], the torque held over the interval before "
          "each sample. Returns zeta_hat (N, " + J + "), or, when any of the options is set, a "
          "dict with 'zeta_hat' and: state=True 'x' (N, " + S + ") and 'p_diag' (N, " + S +
          "), the posterior after each sample; innovations=True 'innovation' (N, " + M +
          "), e = z - H x_prior, and 'nis' (N,), e^T S^-1 e with S = H P_prior H^T + R(k-1), "
          "NaN at dropped samples; truth (N, " + S + ") the true state (NaN where unknown) "
          "gives 'nees' (N,), the NEES over the known entries. A sample that fails raises "
          "deltaest.Error naming its index; the filter is then left as after the sample "
          "before it. A wrong shape or dtype of an argument raises deltaest.Error naming it, "
          "the filter unchanged; dropped: booleans or the integers 0 and 1."));
}

/// run(a, b, ...) for an estimator whose step takes `sizeof...(Cols)` arrays of the given widths
/// and whose estimate() is ζ̂: the arrays (N, Cols) named `names`, the loop as run_samples.
template <typename Filter, int... Cols, std::size_t... I>
py::array_t<double> run_arrays(Filter& f, const std::string& what,
                               const std::array<const char*, sizeof...(Cols)>& names,
                               const std::array<py::object, sizeof...(Cols)>& args,
                               std::index_sequence<I...>) {
  py::ssize_t n = -1;
  const std::array<Array, sizeof...(Cols)> arrays{batch(args[I], names[I], Cols, n)...};
  const std::array<const double*, sizeof...(Cols)> data{arrays[I].data()...};
  using Estimate = std::decay_t<decltype(f.estimate())>;
  Array zeta = empty(n, Estimate::RowsAtCompileTime);
  Status status = Status::kOk;
  const py::ssize_t failed = run_samples(
      n, zeta.mutable_data(), status,
      [&](py::ssize_t k) { return f.step(row<Cols>(data[I], k)...); },
      [&] { return f.estimate(); });
  check_sample(what, failed, status);
  return zeta;
}

template <typename Filter, int... Cols, typename... Names>
void def_run(py::handle cls_handle, const char* name, const char* doc, Names... names) {
  static_assert(sizeof...(Cols) == sizeof...(Names));
  auto cls = py::reinterpret_borrow<py::class_<Filter>>(cls_handle);
  const std::string what = std::string(name) + ".run";
  const std::array<const char*, sizeof...(Cols)> arg_names{names...};
  cls.def(
      "run",
      [what, arg_names](Filter& f, decltype((void)names, py::object())... args) {
        return run_arrays<Filter, Cols...>(f, what, arg_names, {args...},
                                           std::make_index_sequence<sizeof...(Cols)>());
      },
      py::arg(names)..., doc);
}

/// run(dtheta, tau, M, C, G) of the momentum observer of `n` joints on the caller's model:
/// dtheta, tau, G (N, n) and M, C (N, n, n), each sample's matrices row-major as NumPy holds them.
template <int n>
void def_model_momentum_run(py::handle cls_handle) {
  using F = MomentumObserverN<double, n>;
  using RowMat = Eigen::Matrix<double, n, n, Eigen::RowMajor>;
  auto cls = py::reinterpret_borrow<py::class_<F>>(cls_handle);
  const std::string name = "MomentumObserver" + std::to_string(n), what = name + ".run";
  const std::string J = std::to_string(n);
  cls.def(
      "run",
      [what](F& f, const py::object& dtheta, const py::object& tau, const py::object& M,
             const py::object& C, const py::object& G) {
        py::ssize_t k = -1;
        const Array w = batch(dtheta, "dtheta", n, k), t = batch(tau, "tau", n, k),
                    mm = batch(M, "M", n, k, true), cm = batch(C, "C", n, k, true),
                    g = batch(G, "G", n, k);
        Array zeta = empty(k, n);
        Status status = Status::kOk;
        const double *wp = w.data(), *tp = t.data(), *mp = mm.data(), *cp = cm.data(),
                     *gp = g.data();
        const py::ssize_t failed = run_samples(
            k, zeta.mutable_data(), status,
            [&](py::ssize_t i) {
              return f.step(row<n>(wp, i), row<n>(tp, i),
                            Eigen::Map<const RowMat>(mp + i * n * n),
                            Eigen::Map<const RowMat>(cp + i * n * n), row<n>(gp, i));
            },
            [&] { return f.estimate(); });
        check_sample(what, failed, status);
        return zeta;
      },
      py::arg("dtheta"), py::arg("tau"), py::arg("M"), py::arg("C"), py::arg("G"),
      keep_doc("N samples in one call, the loop in C++ with the GIL released; bit-identical to "
               "N calls of step. dtheta, tau, G: (N, " + J + "); M, C: (N, " + J + ", " + J +
               "). Returns zeta_hat (N, " + J + ") [N m]. A sample that fails raises "
               "deltaest.Error naming its index; the observer is then left as after the sample "
               "before it."));
}

}  // namespace

void bind_batch(py::module_& m) {
  def_akf_run<Akf<double>>(m.attr("Akf"), "Akf");
  def_akf_run<AkfDecoupled<double>>(m.attr("AkfDecoupled"), "AkfDecoupled");
  def_akf_run<AkfN<double, 1>>(m.attr("Akf1"), "Akf1");
  def_akf_run<AkfN<double, 6>>(m.attr("Akf6"), "Akf6");
  def_akf_run<AkfDecoupledN<double, 1>>(m.attr("AkfDecoupled1"), "AkfDecoupled1");
  def_akf_run<AkfDecoupledN<double, 6>>(m.attr("AkfDecoupled6"), "AkfDecoupled6");

  def_run<Lfdm<double>, kJoints, kJoints>(
      m.attr("Lfdm"), "Lfdm",
      "N samples in one call, the loop in C++ with the GIL released; bit-identical to N calls "
      "of step. dtheta, tau: (N, 3). Returns zeta_f (N, 3) [N m]. A sample that fails raises "
      "deltaest.Error naming its index; the filter is then left as after the sample before it.",
      "dtheta", "tau");
  def_run<Lfdm<double, 1>, 1, 1>(
      m.attr("Lfdm1"), "Lfdm1",
      "N samples in one call, as Lfdm.run: dtheta, tau (N, 1); returns zeta_f (N, 1) [N m].",
      "dtheta", "tau");
  def_run<Lfdm<double, 6>, 6, 6>(
      m.attr("Lfdm6"), "Lfdm6",
      "N samples in one call, as Lfdm.run: dtheta, tau (N, 6); returns zeta_f (N, 6) [N m].",
      "dtheta", "tau");
  def_run<Amb<double>, kJoints, kJoints, kJoints, kJoints>(
      m.attr("Amb"), "Amb",
      "N samples in one call, the loop in C++ with the GIL released; bit-identical to N calls "
      "of step. theta, dtheta, accel, tau: (N, 3). Returns zeta_hat (N, 3) [N m]. A sample "
      "that fails raises deltaest.Error naming its index; the estimate is then that of the sample "
      "before it.",
      "theta", "dtheta", "accel", "tau");

  def_run<MomentumObserver<double>, kJoints, kJoints, kJoints>(
      m.attr("MomentumObserver"), "MomentumObserver",
      "N samples in one call, the loop in C++ with the GIL released; bit-identical to N calls "
      "of step. theta, dtheta, tau: (N, 3). Returns zeta_hat (N, 3) [N m]. A sample that fails "
      "raises deltaest.Error naming its index; the observer is then left as after the sample "
      "before it.",
      "theta", "dtheta", "tau");
  def_model_momentum_run<1>(m.attr("MomentumObserver1"));
  def_model_momentum_run<kJoints>(m.attr("MomentumObserver3"));
  def_model_momentum_run<6>(m.attr("MomentumObserver6"));
  def_run<Eso<double>, kJoints, kJoints>(
      m.attr("Eso"), "Eso",
      "N samples in one call, the loop in C++ with the GIL released; bit-identical to N calls "
      "of step. theta, tau: (N, 3). Returns zeta_hat (N, 3) [N m]. A sample that fails raises "
      "deltaest.Error naming its index; the observer is then left as after the sample before "
      "it.",
      "theta", "tau");
  def_run<Eso<double, 1>, 1, 1>(
      m.attr("Eso1"), "Eso1",
      "N samples in one call, as Eso.run: theta, tau (N, 1); returns zeta_hat (N, 1) [N m].",
      "theta", "tau");
  def_run<Eso<double, 6>, 6, 6>(
      m.attr("Eso6"), "Eso6",
      "N samples in one call, as Eso.run: theta, tau (N, 6); returns zeta_hat (N, 6) [N m].",
      "theta", "tau");
  def_run<ModelAidedAkf<double>, kMeasurements, kJoints>(
      m.attr("ModelAidedAkf"), "ModelAidedAkf",
      "N samples in one call, the loop in C++ with the GIL released; bit-identical to N calls "
      "of step. z: (N, 6) [rad, rad/s]; u: (N, 3) [N m], the torque held over the interval "
      "before each sample. Returns zeta_hat (N, 3) [N m]. A sample that fails raises "
      "deltaest.Error naming its index; the filter is then left as after the sample before it.",
      "z", "u");
}

}  // namespace deltaest::python
