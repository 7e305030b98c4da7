#pragma once
// Internal: the one place the BLAS/LAPACK routines jamvib calls directly are declared
// (Fortran calling convention: every argument by pointer, column-major arrays, a trailing
// underscore). The library links whichever LAPACK CMake found (LAPACK::LAPACK); OpenBLAS
// provides both on the reference machines.

extern "C" {

/// C ← α op(A) op(B) + β C (BLAS level 3).
void dgemm_(const char* transa, const char* transb, const int* m, const int* n, const int* k, const double* alpha,
            const double* a, const int* lda, const double* b, const int* ldb, const double* beta, double* c,
            const int* ldc);

/// Householder reduction of a symmetric matrix to tridiagonal form (LAPACK).
void dsytrd_(const char* uplo, const int* n, double* a, const int* lda, double* d, double* e, double* tau, double* work,
             const int* lwork, int* info);

/// Eigenpairs of a symmetric tridiagonal matrix by divide and conquer (LAPACK).
void dstedc_(const char* compz, const int* n, double* d, double* e, double* z, const int* ldz, double* work,
             const int* lwork, int* iwork, const int* liwork, int* info);

/// Eigenvalues (ascending) and eigenvectors of a symmetric tridiagonal matrix by implicit QL/QR
/// (LAPACK): d holds the diagonal, e the n − 1 off-diagonal entries (both overwritten).
void dstev_(const char* jobz, const int* n, double* d, double* e, double* z, const int* ldz, double* work, int* info);

/// The triangular factor T of a block of Householder reflectors (LAPACK).
void dlarft_(const char* direct, const char* storev, const int* n, const int* k, double* v, const int* ldv,
             const double* tau, double* t, const int* ldt);

/// Applies a block of Householder reflectors (I − V T Vᵀ) to a matrix (LAPACK).
void dlarfb_(const char* side, const char* trans, const char* direct, const char* storev, const int* m, const int* n,
             const int* k, const double* v, const int* ldv, const double* t, const int* ldt, double* c, const int* ldc,
             double* work, const int* ldwork);
}
