/* UV rasterisation of a low-poly mesh (heightnorm/bake/raster.py): one work item per
 * triangle, over its texel bounding box; each texel keeps the lowest triangle index that
 * covers its centre (best_centre) and that touches it (best_touch: the edges grown by half a
 * texel square along their normals), by atomic minimum, so overlaps resolve the same way
 * every time.
 *
 * box: int4 (x0, y0, x1, y1) per triangle, inclusive, empty (x1 < x0) for triangles skipped.
 * edge: three float4 per triangle, (a, b, c, grow) of e(x, y) = a (x - x0) + b (y - y0) + c,
 * >= 0 inside, with (x, y) the texel's column and row.
 */

kernel void raster_uvs(global const int4 *box, global const float4 *edge, int triangles,
                       int width, global int *best_centre, global int *best_touch)
{
    int t = get_global_id(0);
    if (t >= triangles)
        return;
    int4 b = box[t];
    float4 e0 = edge[3 * t], e1 = edge[3 * t + 1], e2 = edge[3 * t + 2];
    for (int y = b.y; y <= b.w; ++y) {
        float fy = (float)(y - b.y);
        float r0 = e0.y * fy + e0.z, r1 = e1.y * fy + e1.z, r2 = e2.y * fy + e2.z;
        for (int x = b.x; x <= b.z; ++x) {
            float fx = (float)(x - b.x);
            float v0 = e0.x * fx + r0, v1 = e1.x * fx + r1, v2 = e2.x * fx + r2;
            int touch = v0 + e0.w >= 0.0f && v1 + e1.w >= 0.0f && v2 + e2.w >= 0.0f;
            if (!touch)
                continue;
            int texel = y * width + x;
            atomic_min(best_touch + texel, t);
            if (v0 >= 0.0f && v1 >= 0.0f && v2 >= 0.0f)
                atomic_min(best_centre + texel, t);
        }
    }
}
