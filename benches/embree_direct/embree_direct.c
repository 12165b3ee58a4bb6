/* Embree 4 called directly from C, one rtcIntersect1 / rtcOccluded1 per ray, with the
 * device configured by a string (e.g. "isa=avx2"), so Embree's ISA can be chosen; the
 * embreex bindings cannot do that. Built and driven by embree_direct.py against the
 * libembree4 that the embreex wheel bundles; the declarations below are the few parts of
 * Embree's API this needs (the wheel ships no headers). */
#include <pmmintrin.h>
#include <stddef.h>
#include <string.h>
#include <time.h>
#include <xmmintrin.h>

typedef void *RTCDevice;
typedef void *RTCScene;
typedef void *RTCGeometry;
RTCDevice rtcNewDevice(const char *config);
RTCScene rtcNewScene(RTCDevice);
RTCGeometry rtcNewGeometry(RTCDevice, int type);
void *rtcSetNewGeometryBuffer(RTCGeometry, int type, unsigned slot, int format, size_t stride,
                              size_t count);
void rtcCommitGeometry(RTCGeometry);
unsigned rtcAttachGeometry(RTCScene, RTCGeometry);
void rtcReleaseGeometry(RTCGeometry);
void rtcCommitScene(RTCScene);
void rtcReleaseScene(RTCScene);
void rtcReleaseDevice(RTCDevice);

enum { GEOMETRY_TYPE_TRIANGLE = 0, BUFFER_TYPE_INDEX = 0, BUFFER_TYPE_VERTEX = 1 };
enum { FORMAT_UINT3 = 0x5003, FORMAT_FLOAT3 = 0x9003 };
enum { INVALID_ID = -1 };

typedef struct __attribute__((aligned(16))) {
  float org_x, org_y, org_z, tnear, dir_x, dir_y, dir_z, time, tfar;
  unsigned mask, id, flags;
} Ray;
/* RTCHit with room to spare after geomID (instance ids, whatever the build's levels). */
typedef struct __attribute__((aligned(16))) {
  Ray ray;
  float Ng_x, Ng_y, Ng_z, u, v;
  unsigned primID, geomID, inst[16];
} RayHit;
void rtcIntersect1(RTCScene, RayHit *, void *args);
void rtcOccluded1(RTCScene, Ray *, void *args);

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + t.tv_nsec * 1e-9;
}

/* Builds the scene, traces every ray (records of 8 floats: ox oy oz tmin dx dy dz tmax)
 * once untimed and `reps` times timed, and returns the fastest pass in seconds and the
 * build time in *build_s. out[i]: the hit prim (closest) or 0 when occluded, -1 if none. */
double embree_trace(const char *config, const float *vertices, int nv, const unsigned *faces,
                    int nf, const float *rays, int n, int occlusion, int reps, int *out,
                    double *build_s) {
  _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
  _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
  RTCDevice device = rtcNewDevice(config);
  if (!device) return -1.0;
  RTCScene scene = rtcNewScene(device);
  RTCGeometry g = rtcNewGeometry(device, GEOMETRY_TYPE_TRIANGLE);
  float *vb = rtcSetNewGeometryBuffer(g, BUFFER_TYPE_VERTEX, 0, FORMAT_FLOAT3, 12, nv);
  unsigned *ib = rtcSetNewGeometryBuffer(g, BUFFER_TYPE_INDEX, 0, FORMAT_UINT3, 12, nf);
  if (!vb || !ib) return -1.0;
  memcpy(vb, vertices, 12 * (size_t)nv);
  memcpy(ib, faces, 12 * (size_t)nf);
  rtcCommitGeometry(g);
  rtcAttachGeometry(scene, g);
  rtcReleaseGeometry(g);
  double t0 = now();
  rtcCommitScene(scene);
  *build_s = now() - t0;
  double best = 1e30;
  for (int rep = 0; rep <= reps; rep++) {
    t0 = now();
    for (int i = 0; i < n; i++) {
      const float *r = rays + 8 * (size_t)i;
      RayHit rh;
      rh.ray.org_x = r[0]; rh.ray.org_y = r[1]; rh.ray.org_z = r[2]; rh.ray.tnear = r[3];
      rh.ray.dir_x = r[4]; rh.ray.dir_y = r[5]; rh.ray.dir_z = r[6]; rh.ray.time = 0.0f;
      rh.ray.tfar = r[7]; rh.ray.mask = ~0u; rh.ray.id = 0; rh.ray.flags = 0;
      rh.geomID = (unsigned)INVALID_ID; rh.primID = (unsigned)INVALID_ID;
      if (occlusion) {
        rtcOccluded1(scene, &rh.ray, NULL);
        out[i] = rh.ray.tfar < 0.0f ? 0 : INVALID_ID; /* tfar = -inf when occluded */
      } else {
        rtcIntersect1(scene, &rh, NULL);
        out[i] = rh.geomID == (unsigned)INVALID_ID ? INVALID_ID : (int)rh.primID;
      }
    }
    double dt = now() - t0;
    if (rep > 0 && dt < best) best = dt; /* pass 0 is the warm-up */
  }
  rtcReleaseScene(scene);
  rtcReleaseDevice(device);
  return best;
}
