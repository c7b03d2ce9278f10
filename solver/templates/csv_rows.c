/* The result table's rows as CSV text, each number as C's and Python's "%.15g" spells it (solver/csv_rows.py).
 *
 * A number's 15 significant digits are N = round(|v| 10^k), k = 14 - floor(log10 |v|), computed in
 * x87 extended precision (64-bit significand): 10^k is exact up to k = 27 and the scaling takes at
 * most two roundings, so N before rounding is within 2 * 2^-64 * 10^15 ~ 1.1e-4 of the exact
 * |v| 10^k. Where its fraction is within 1e-3 of one half, or k is out of range, or long double has
 * no 64-bit significand, the number goes to snprintf (exact, as Python's): the text is the same
 * either way. NaN is written "nan" whatever its sign bit (Python's spelling; glibc writes "-nan"). */

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#define BG_EXPORT __attribute__((visibility("default")))
#define BG_NUMBER_MAX 32      /* "-1.23456789012345e-308" is 22 characters */

static const long double bg_pow10[28] = {
    1e0L, 1e1L, 1e2L, 1e3L, 1e4L, 1e5L, 1e6L, 1e7L, 1e8L, 1e9L, 1e10L, 1e11L, 1e12L, 1e13L, 1e14L,
    1e15L, 1e16L, 1e17L, 1e18L, 1e19L, 1e20L, 1e21L, 1e22L, 1e23L, 1e24L, 1e25L, 1e26L, 1e27L};

/* |v| 10^k in extended precision, at most two roundings; 0 if |k| > 54. */
static int bg_scaled(double a, int k, long double *n) {
    long double x = a;
    int s = k < 0 ? -k : k;
    if (s > 54) return 0;
    int s1 = s > 27 ? 27 : s, s2 = s - s1;
    if (k >= 0) x = x * bg_pow10[s1] * bg_pow10[s2];
    else x = x / bg_pow10[s1] / bg_pow10[s2];
    *n = x;
    return 1;
}

static int bg_exact(double v, char *out) {
    return snprintf(out, BG_NUMBER_MAX, "%.15g", v);
}

/* v as "%.15g" into out -> its length. */
static int bg_number(double v, char *out) {
    char *o = out;
    if (v != v) return memcpy(out, "nan", 3), 3;
    if (v == 0.0) return signbit(v) ? (memcpy(out, "-0", 2), 2) : (out[0] = '0', 1);
    if (isinf(v)) return v > 0 ? (memcpy(out, "inf", 3), 3) : (memcpy(out, "-inf", 4), 4);
    if (LDBL_MANT_DIG < 64) return bg_exact(v, out);
    double a = fabs(v);
    int e = (int)floor(log10(a));
    long double n;
    if (!bg_scaled(a, 14 - e, &n)) return bg_exact(v, out);
    if (n < 1e14L) {
        e--;
        if (!bg_scaled(a, 14 - e, &n)) return bg_exact(v, out);
    } else if (n >= 1e15L) {
        e++;
        if (!bg_scaled(a, 14 - e, &n)) return bg_exact(v, out);
    }
    if (!(n >= 1e14L && n < 1e15L)) return bg_exact(v, out);
    long double whole = floorl(n), frac = n - whole;
    if (fabsl(frac - 0.5L) < 1e-3L) return bg_exact(v, out);      /* near a tie: decided exactly */
    unsigned long long N = (unsigned long long)whole + (frac > 0.5L);
    if (N == 1000000000000000ULL) N = 100000000000000ULL, e++;
    char d[15];
    for (int i = 14; i >= 0; i--) d[i] = (char)('0' + N % 10), N /= 10;
    int nd = 15;
    while (nd > 1 && d[nd - 1] == '0') nd--;
    if (v < 0) *o++ = '-';
    if (e >= -4 && e < 15) {                   /* %f style, P - 1 - e decimals, trailing zeros dropped */
        if (e >= 0) {
            memcpy(o, d, e + 1), o += e + 1;
            if (nd > e + 1) *o++ = '.', memcpy(o, d + e + 1, nd - e - 1), o += nd - e - 1;
        } else {
            *o++ = '0', *o++ = '.';
            for (int i = 0; i < -e - 1; i++) *o++ = '0';
            memcpy(o, d, nd), o += nd;
        }
    } else {                                   /* %e style: d.ddd e+XX, at least two exponent digits */
        *o++ = d[0];
        if (nd > 1) *o++ = '.', memcpy(o, d + 1, nd - 1), o += nd - 1;
        *o++ = 'e', *o++ = e < 0 ? '-' : '+';
        int x = e < 0 ? -e : e;
        if (x >= 100) *o++ = (char)('0' + x / 100);
        *o++ = (char)('0' + x / 10 % 10), *o++ = (char)('0' + x % 10);
    }
    return (int)(o - out);
}

/* rows x cols values (row-major) as CSV lines ("," between, "\r\n" after each) into out, which holds
 * at least rows * (cols * BG_NUMBER_MAX + 2) bytes -> the bytes written. */
BG_EXPORT long bg_csv_rows(const double *data, long rows, long cols, char *out) {
    char *o = out;
    for (long r = 0; r < rows; r++) {
        for (long c = 0; c < cols; c++) {
            if (c) *o++ = ',';
            o += bg_number(data[r * cols + c], o);
        }
        *o++ = '\r', *o++ = '\n';
    }
    return (long)(o - out);
}

BG_EXPORT int bg_csv_number_max(void) { return BG_NUMBER_MAX; }
