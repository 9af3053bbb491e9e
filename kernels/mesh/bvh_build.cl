/* Building the bounding volume hierarchy of kernels/bvh.h: one tree level per launch, one work
 * item per node of the level (heightnorm/mesh/bvh.py drives the levels and allocates nodes).
 *
 * rec: two float4 per triangle, (box minimum, as_float(original index)) and (box maximum, 0),
 * reordered in place: a node owns rec[start .. start + count) and its children own the two
 * parts its partition leaves there, the left one first.
 *
 * Per node: its box and its triangles' centroid bounds (one pass); unless it is small enough to
 * be a leaf outright, the triangles are binned by centroid along the longest centroid axis and
 * the split between bins with the lowest surface area heuristic cost
 *     area(L) n(L) + area(R) n(R)
 * is taken (a second pass), unless a leaf is cheaper; then the range is partitioned in place
 * (a third pass). Centroids that all fall in one bin are split by count, in their order.
 *
 * Out per node: box[2 node] = (minimum, 0), box[2 node + 1] = (maximum, 0), and left[node] =
 * the left child's triangle count, or -1 for a leaf.
 *
 * Host defines (heightnorm/cl/constants.py): BVH_MAX_LEAF, BVH_LEAF_ALWAYS, BVH_TRAVERSAL_COST,
 * BVH_BINS, and the bin classes BVH_SMALL / BVH_SMALL_BINS, BVH_MEDIUM / BVH_MEDIUM_BINS (nodes
 * of at most BVH_SMALL triangles get BVH_SMALL_BINS bins, ...).
 */

#if !defined(BVH_MAX_LEAF) || !defined(BVH_LEAF_ALWAYS) || !defined(BVH_TRAVERSAL_COST) || \
    !defined(BVH_BINS) || !defined(BVH_SMALL) || !defined(BVH_SMALL_BINS) || \
    !defined(BVH_MEDIUM) || !defined(BVH_MEDIUM_BINS)
#error "BVH_*: defined by the host (heightnorm/cl/constants.py)"
#endif

/* plain selects: PoCL's fmin / fmax are library calls */
#define BB_MIN(a, b) ((a) < (b) ? (a) : (b))
#define BB_MAX(a, b) ((a) > (b) ? (a) : (b))

inline float box_area(float3 lo, float3 hi)
{
    float3 d = hi - lo;
    d = d > 0.0f ? d : (float3)(0.0f);
    return 2.0f * (d.x * d.y + d.y * d.z + d.z * d.x);
}

inline float axis_of(float3 v, int axis)
{
    return axis == 0 ? v.x : (axis == 1 ? v.y : v.z);
}

/* the bin of a centroid (twice the centre: lo + hi) along the split axis */
inline int bin_of(float c2, float origin, float scale, int bins)
{
    int b = (int)((c2 - origin) * scale);
    b = b < bins - 1 ? b : bins - 1;
    return b > 0 ? b : 0;
}

kernel void bvh_split(global float4 *rec, global const int *node_start,
                      global const int *node_count, global float4 *box, global int *left,
                      int nodes)
{
    int k = get_global_id(0);
    if (k >= nodes)
        return;
    int start = node_start[k], count = node_count[k], end = start + count;

    float3 lo = (float3)(INFINITY), hi = (float3)(-INFINITY);
    float3 clo = (float3)(INFINITY), chi = (float3)(-INFINITY);
    for (int i = start; i < end; ++i) {
        float3 a = rec[2 * i].xyz, b = rec[2 * i + 1].xyz;
        float3 c = a + b;
        lo = BB_MIN(lo, a);
        hi = BB_MAX(hi, b);
        clo = BB_MIN(clo, c);
        chi = BB_MAX(chi, c);
    }
    box[2 * k] = (float4)(lo, 0.0f);
    box[2 * k + 1] = (float4)(hi, 0.0f);
    if (count <= BVH_LEAF_ALWAYS) {
        left[k] = -1;
        return;
    }

    int bins = count <= BVH_SMALL ? BVH_SMALL_BINS
                                  : (count <= BVH_MEDIUM ? BVH_MEDIUM_BINS : BVH_BINS);
    float3 extent = chi - clo;
    int axis = extent.y > extent.x ? 1 : 0;
    axis = extent.z > axis_of(extent, axis) ? 2 : axis;
    float ext = axis_of(extent, axis);
    float origin = axis_of(clo, axis);
    float scale = ext > 0.0f ? (float)bins / ext : 0.0f;

    int bin_n[BVH_BINS];
    float3 bin_lo[BVH_BINS], bin_hi[BVH_BINS];
    for (int b = 0; b < bins; ++b) {
        bin_n[b] = 0;
        bin_lo[b] = (float3)(INFINITY);
        bin_hi[b] = (float3)(-INFINITY);
    }
    for (int i = start; i < end; ++i) {
        float3 a = rec[2 * i].xyz, c = rec[2 * i + 1].xyz;
        int b = bin_of(axis_of(a, axis) + axis_of(c, axis), origin, scale, bins);
        bin_n[b] += 1;
        bin_lo[b] = BB_MIN(bin_lo[b], a);
        bin_hi[b] = BB_MAX(bin_hi[b], c);
    }

    /* costs of the splits after bin s (s = 0 .. bins - 2): the right sides swept first */
    float right_area[BVH_BINS];
    int right_n[BVH_BINS];
    float3 rlo = (float3)(INFINITY), rhi = (float3)(-INFINITY);
    int rn = 0;
    for (int b = bins - 1; b > 0; --b) {
        rlo = BB_MIN(rlo, bin_lo[b]);
        rhi = BB_MAX(rhi, bin_hi[b]);
        rn += bin_n[b];
        right_area[b] = box_area(rlo, rhi);
        right_n[b] = rn;
    }
    float best = INFINITY;
    int split = -1;
    float3 llo = (float3)(INFINITY), lhi = (float3)(-INFINITY);
    int ln = 0;
    for (int s = 0; s < bins - 1; ++s) {
        llo = BB_MIN(llo, bin_lo[s]);
        lhi = BB_MAX(lhi, bin_hi[s]);
        ln += bin_n[s];
        int r = right_n[s + 1];
        if (ln > 0 && r > 0) {
            float cost = box_area(llo, lhi) * (float)ln + right_area[s + 1] * (float)r;
            if (cost < best) {
                best = cost;
                split = s;
            }
        }
    }
    if (split < 0) {
        /* every centroid in one bin: a leaf if small enough, else halves by count */
        left[k] = count <= BVH_MAX_LEAF ? -1 : count / 2;
        return;
    }
    float node_area = BB_MAX(box_area(lo, hi), 1e-30f);
    float split_cost = (float)BVH_TRAVERSAL_COST + best / node_area;
    if (count <= BVH_MAX_LEAF && split_cost >= (float)count) {
        left[k] = -1;
        return;
    }

    /* partition: bins 0 .. split to the front */
    int i = start, j = end - 1;
    while (i <= j) {
        float4 a = rec[2 * i], c = rec[2 * i + 1];
        int b = bin_of(axis_of(a.xyz, axis) + axis_of(c.xyz, axis), origin, scale, bins);
        if (b <= split) {
            ++i;
        } else {
            rec[2 * i] = rec[2 * j];
            rec[2 * i + 1] = rec[2 * j + 1];
            rec[2 * j] = a;
            rec[2 * j + 1] = c;
            --j;
        }
    }
    left[k] = i - start;
}
