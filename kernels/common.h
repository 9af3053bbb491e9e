/* Shared helpers for heightnorm's kernels: edge indexing and normal packing.
 *
 * Written for PoCL's loop vectorizer as much as for GPUs: helpers are inline, use arithmetic and
 * ternaries instead of clamp()/min()/max()/normalize() calls, and kernels avoid early returns.
 */
#ifndef HEIGHTNORM_COMMON_H
#define HEIGHTNORM_COMMON_H

/* No fused multiply-add contraction: results are the same bits on every device, and the packed
 * output equals packing the float normals on the host. */
#pragma OPENCL FP_CONTRACT OFF

/* Edge modes; the values are the ones heightnorm.normals passes as the `edge` argument. */
#define EDGE_WRAP 0   /* tileable: index -1 is n - 1 */
#define EDGE_CLAMP 1  /* border pixel repeated */
#define EDGE_MIRROR 2 /* reflected about the border pixel, which is not repeated: -1 -> 1 */

/* Map any index i onto [0, n) by the edge rule. */
inline int edge_index(int i, int n, int edge)
{
    int r;
    if (edge == EDGE_WRAP) {
        r = i % n;
        r = r < 0 ? r + n : r;
    } else if (edge == EDGE_CLAMP) {
        r = i < 0 ? 0 : (i >= n ? n - 1 : i);
    } else {
        int p = 2 * (n - 1);
        if (p == 0) {
            r = 0;
        } else {
            r = i % p;
            r = r < 0 ? r + p : r;
            r = r >= n ? p - r : r;
        }
    }
    return r;
}

/* Packing of a unit-normal component n in [-1, 1] to round-to-nearest of (n + 1) / 2 * max,
 * where half_max = max / 2. The argument is >= 0, so the conversion truncates like floor(). */
#define PACK_UNORM(n, half_max) (((n) + 1.0f) * (half_max) + 0.5f)

#endif
