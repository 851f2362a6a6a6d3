// Debian bookworm's libghmm1 (0.9~rc3-4) was built against ATLAS's C LAPACK interface
// (clapack_dgetrf, clapack_dgetri, clapack_dpotrf) but only depends on liblapack.so.3; with the
// reference LAPACK that Debian installs by default these symbols are missing and nothing links
// against libghmm. These three definitions supply them on top of the Fortran LAPACK that
// libghmm already loads, so no system-wide BLAS/LAPACK switch (libatlas3-base) is needed.
//
// Row-major input is the transpose in Fortran's column-major view: getrf + getri then return
// inv(A^T) in column-major order, i.e. inv(A) in row-major order, and det(A^T) = det(A), so the
// inverse and determinant GHMM computes (matrixop.c: invert_det) are exact for any matrix; the
// pivots are returned 0-based as ATLAS does. dpotrf (Cholesky, only used on covariances) maps
// row-major upper to column-major lower of the same memory, exact for symmetric input.

#include <cstddef>
#include <vector>

extern "C" {
void dgetrf_(const int* m, const int* n, double* a, const int* lda, int* ipiv, int* info);
void dgetri_(const int* n, double* a, const int* lda, const int* ipiv, double* work,
             const int* lwork, int* info);
void dpotrf_(const char* uplo, const int* n, double* a, const int* lda, int* info,
             std::size_t uplo_len);

// ATLAS/CBLAS enum values.
constexpr int kRowMajor = 101, kColMajor = 102, kUpper = 121, kLower = 122;

int clapack_dgetrf(int order, int m, int n, double* a, int lda, int* ipiv) {
  if ((order != kRowMajor && order != kColMajor) || m != n) return -1;
  int info = 0;
  dgetrf_(&m, &n, a, &lda, ipiv, &info);
  for (int i = 0; i < n; ++i) --ipiv[i];  // 1-based (Fortran) -> 0-based (ATLAS)
  return info;
}

int clapack_dgetri(int order, int n, double* a, int lda, const int* ipiv) {
  if (order != kRowMajor && order != kColMajor) return -1;
  std::vector<int> piv(ipiv, ipiv + n);
  for (int& p : piv) ++p;
  int info = 0, lwork = -1;
  double size = 0.0;
  dgetri_(&n, a, &lda, piv.data(), &size, &lwork, &info);
  lwork = static_cast<int>(size) > n ? static_cast<int>(size) : n;
  std::vector<double> work(static_cast<std::size_t>(lwork));
  dgetri_(&n, a, &lda, piv.data(), work.data(), &lwork, &info);
  return info;
}

int clapack_dpotrf(int order, int uplo, int n, double* a, int lda) {
  if ((order != kRowMajor && order != kColMajor) || (uplo != kUpper && uplo != kLower)) return -1;
  // Row-major upper = column-major lower of the same memory.
  const bool upper_in_fortran = (order == kColMajor) == (uplo == kUpper);
  const char u = upper_in_fortran ? 'U' : 'L';
  int info = 0;
  dpotrf_(&u, &n, a, &lda, &info, 1);
  return info;
}
}
