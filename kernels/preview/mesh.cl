/* Lighting preview on the user's own mesh (heightnorm/preview/mesh.py): one pixel per work item,
 * the camera ray traced through the mesh's hierarchy (kernels/bvh.h), nearest hit either face.
 *
 * The tangent frame is decoded the way MikkTSpace-synced renderers (Blender, Unity) decode it,
 * so that a map baked by heightnorm.bake shows no seams: the interpolated normal N and tangent T
 * are *not* normalised or re-orthogonalised, the bitangent is per pixel, B = w * cross(N, T),
 * and n = normalize(m.x T + m.y B + m.z N) with m the unit map sample. N goes to world space
 * with the inverse-transpose of the world matrix, T with the world matrix. Textures are those
 * the preview.cl preparation kernels make (4 floats per texel, strength and convention already
 * applied); the shading is the preview's (see kernels/preview/preview.cl):
 *   rgb = albedo * (ambient + (1 - ambient) * max(n.L, 0)) + specular * max(n.H, 0)^shininess
 * clamped, sRGB-encoded, rounded; misses get the background.
 *
 * Host defines: BVH_STACK, and the scene array's offsets SC_* (heightnorm/cl/constants.py).
 */
#include "bvh.h"

#if !defined(SC_OBJECT) || !defined(SC_WORLD) || !defined(SC_NORMAL) || !defined(SC_EYE_OBJ) || \
    !defined(SC_EYE_Z) || !defined(SC_PIXEL) || !defined(SC_LIGHT) || !defined(SC_AMBIENT) || \
    !defined(SC_SPECULAR) || !defined(SC_SHININESS) || !defined(SC_BACKGROUND) || \
    !defined(SC_COUNT)
#error "SC_*: defined by the host (heightnorm/cl/constants.py)"
#endif

inline float3 mat3_apply(__constant const float *m, float3 a)
{
    return (float3)(m[0] * a.x + m[1] * a.y + m[2] * a.z, m[3] * a.x + m[4] * a.y + m[5] * a.z,
                    m[6] * a.x + m[7] * a.y + m[8] * a.z);
}

/* Bilinear, wrapping sample at (u, v) (v up the rows), as preview.cl's sample_wrap. */
inline float3 sample_bilinear(__global const float4 *tex, int w, int h, float u, float v)
{
    u = (u == u && fabs(u) < 1e6f) ? u : 0.0f;
    v = (v == v && fabs(v) < 1e6f) ? v : 0.0f;
    float x = (u - floor(u)) * (float)w - 0.5f;
    float y = (1.0f - (v - floor(v))) * (float)h - 0.5f;
    float xf = floor(x), yf = floor(y);
    float fx = x - xf, fy = y - yf;
    int x0 = (int)xf, y0 = (int)yf;
    x0 = x0 < 0 ? x0 + w : (x0 >= w ? x0 - w : x0);
    y0 = y0 < 0 ? y0 + h : (y0 >= h ? y0 - h : y0);
    int x1 = x0 + 1 >= w ? 0 : x0 + 1;
    int y1 = y0 + 1 >= h ? 0 : y0 + 1;
    float3 a = tex[y0 * w + x0].xyz, b = tex[y0 * w + x1].xyz;
    float3 top = a + (b - a) * fx;
    a = tex[y1 * w + x0].xyz;
    b = tex[y1 * w + x1].xyz;
    float3 bottom = a + (b - a) * fx;
    return top + (bottom - top) * fy;
}

inline float pow01(float x, float y) { return x > 1e-30f ? exp2(y * log2(x)) : 0.0f; }

inline float srgb_encode1(float c)
{
    c = c > 0.0f ? (c < 1.0f ? c : 1.0f) : 0.0f;
    return c <= 0.0031308f ? 12.92f * c : 1.055f * pow01(c, 1.0f / 2.4f) - 0.055f;
}

/* positions, normals: 3 floats per corner; tangents 4 (w = sign); uvs 2; corner c of
 * triangle k is 3k + c. nodes, tris, tri_index: the hierarchy (kernels/bvh.h). */
kernel void preview_mesh(global uchar *out, int width, int height, constant const float *scene,
                         global const float4 *normal_tex, int normal_w, int normal_h,
                         global const float4 *albedo_tex, int albedo_w, int albedo_h,
                         global const float *positions, global const float *normals,
                         global const float *tangents, global const float *uvs,
                         global const float4 *nodes, global const float4 *tris,
                         global const int *tri_index)
{
    int px = get_global_id(0), py = get_global_id(1);
    if (px >= width || py >= height) return;
    float pixel = scene[SC_PIXEL];
    float3 dir = normalize((float3)(((float)(2 * px + 1) - (float)width) * pixel,
                                    ((float)height - (float)(2 * py + 1)) * pixel, -1.0f));
    float3 ro = (float3)(scene[SC_EYE_OBJ], scene[SC_EYE_OBJ + 1], scene[SC_EYE_OBJ + 2]);
    float3 rd = mat3_apply(scene + SC_OBJECT, dir);
    /* start on the mesh's bounding sphere (radius 1 at the origin): less rounding in the hits */
    float qb = dot(ro, rd), qa = dot(rd, rd), qc = dot(ro, ro) - 1.0001f;
    float disc = qb * qb - qa * qc;
    float t, u, v;
    int slot;
    int hit = 0;
    if (disc >= 0.0f) {
        float enter = fmax((-qb - sqrt(disc)) / qa, 0.0f);
        ro += enter * rd;
        hit = bvh_nearest(nodes, tris, ro, rd, 0.0f, INFINITY, &t, &u, &v, &slot);
    }
    float3 rgb;
    if (hit) {
        int c = 3 * tri_index[slot];
        float b0 = 1.0f - u - v;
        float3 n = b0 * vload3(c, normals) + u * vload3(c + 1, normals) + v * vload3(c + 2, normals);
        float4 t0 = vload4(c, tangents), t1 = vload4(c + 1, tangents), t2 = vload4(c + 2, tangents);
        float3 tg = b0 * t0.xyz + u * t1.xyz + v * t2.xyz;
        float sign = t0.w < 0.0f ? -1.0f : 1.0f;
        float2 uv = b0 * vload2(c, uvs) + u * vload2(c + 1, uvs) + v * vload2(c + 2, uvs);
        n = mat3_apply(scene + SC_NORMAL, n);
        tg = mat3_apply(scene + SC_WORLD, tg);
        float3 bt = sign * cross(n, tg);
        float3 m = sample_bilinear(normal_tex, normal_w, normal_h, uv.x, uv.y);
        float m2 = dot(m, m);
        m = m2 > 0.0f ? m * rsqrt(m2) : (float3)(0.0f, 0.0f, 1.0f);
        float3 nw = m.x * tg + m.y * bt + m.z * n;
        float l2 = dot(nw, nw);
        nw = l2 > 0.0f ? nw * rsqrt(l2) : (float3)(0.0f, 0.0f, 1.0f);
        /* a back face (the geometric normal, in object space, along the ray): shade its side */
        if (dot(cross(tris[3 * slot + 1].xyz, tris[3 * slot + 2].xyz), rd) > 0.0f) nw = -nw;
        float3 l = (float3)(scene[SC_LIGHT], scene[SC_LIGHT + 1], scene[SC_LIGHT + 2]);
        float3 hv = normalize(l - dir);
        float ndl = dot(nw, l);
        float ambient = scene[SC_AMBIENT];
        float diffuse = ambient + (1.0f - ambient) * fmax(ndl, 0.0f);
        float spec = ndl > 0.0f ? scene[SC_SPECULAR] * pow01(dot(nw, hv), scene[SC_SHININESS])
                                : 0.0f;
        float3 albedo = sample_bilinear(albedo_tex, albedo_w, albedo_h, uv.x, uv.y);
        float3 lin = albedo * diffuse + spec;
        rgb = (float3)(srgb_encode1(lin.x), srgb_encode1(lin.y), srgb_encode1(lin.z)) * 255.0f
              + 0.5f;
    } else {
        rgb = (float3)(scene[SC_BACKGROUND], scene[SC_BACKGROUND + 1], scene[SC_BACKGROUND + 2]);
    }
    size_t o = 3 * ((size_t)py * (size_t)width + (size_t)px);
    out[o] = (uchar)rgb.x;
    out[o + 1] = (uchar)rgb.y;
    out[o + 2] = (uchar)rgb.z;
}
