/* A C program against the static library: plans scenario 1 (a stationary van 150 m ahead of
   a host at 80 km/h) in closed loop with the planner's own model, and checks the result:
   the host steers past the van without touching it and returns to its lane; a NaN input is
   refused with the right code and field; every other error code is produced by the input it
   names, with its field; settings out of range are refused naming the field, and a longer
   host passes the van with more room; reset_from ramps the next plan from the control it is
   given; a forecast at constant velocity plans as none, an unusable one (a NaN point, a
   negative extent) is flagged and not used; uninitialised storage and NULL pointers are
   refused. Exit 0 on pass. */
#include "rocmpc.h"
#include <math.h>
#include <stdio.h>
#include <string.h>

static RocmpcPlanner planner; /* caller-provided storage, no heap */

/* The planner's own model: the double integrator of eq. 1 under the plan's first control for
   one step of ts seconds. */
static void step(RocmpcState *x, const RocmpcPlan *plan, float ts) {
  x->s += ts * x->vs + 0.5f * ts * ts * plan->a_s;
  x->vs += ts * plan->a_s;
  x->d += ts * x->vd + 0.5f * ts * ts * plan->a_d;
  x->vd += ts * plan->a_d;
}

int main(void) {
  if (sizeof(RocmpcPlanner) != rocmpc_planner_bytes()) {
    printf("FAIL: sizeof(RocmpcPlanner) %zu, library says %zu\n", sizeof(RocmpcPlanner), rocmpc_planner_bytes());
    return 1;
  }
  RocmpcScene scene;
  RocmpcPlan plan;
  memset(&scene, 0, sizeof scene);
  if (rocmpc_init(NULL) != RocmpcError_NullPointer ||
      rocmpc_plan(NULL, &scene, &plan) != RocmpcError_NullPointer ||
      rocmpc_plan(&planner, NULL, &plan) != RocmpcError_NullPointer ||
      rocmpc_plan(&planner, &scene, NULL) != RocmpcError_NullPointer) {
    printf("FAIL: a NULL pointer not refused with RocmpcError_NullPointer\n");
    return 1;
  }
  if (rocmpc_plan(&planner, &scene, &plan) != RocmpcError_NotInitialised) {
    printf("FAIL: uninitialised storage accepted\n");
    return 1;
  }
  if (rocmpc_init(&planner) != RocmpcError_Ok) {
    printf("FAIL: init\n");
    return 1;
  }
  const float ts = 0.25f, v0 = 80.0f / 3.6f;
  const uint64_t ts_ns = 250000000u;
  scene.lanes = 2;
  scene.lane_width = 3.0f;
  scene.target_lane = 0;
  scene.target_speed = v0;
  scene.ego = (RocmpcState){.s = 0.0f, .vs = v0, .d = 1.5f, .vd = 0.0f};
  scene.obstacle_count = 1;
  scene.obstacles[0] = (RocmpcObstacle){.id = 7, .length = 4.57f, .width = 1.84f, .state = {.s = 150.0f, .vs = 0.0f, .d = 1.5f, .vd = 0.0f}};
  float max_d = 0.0f, min_gap = 1e9f;
  int steered = 0, fallbacks = 0, passed_left = 0;
  for (int k = 0; k < 120; ++k) {
    scene.time_ns = (uint64_t)k * ts_ns;
    RocmpcError e = rocmpc_plan(&planner, &scene, &plan);
    if (e != RocmpcError_Ok) {
      printf("FAIL: step %d error %d field %u\n", k, (int)e, plan.error_field);
      return 1;
    }
    fallbacks += plan.fallback;
    steered += plan.decision == 1;
    passed_left += plan.sides[0] == 1;
    /* The plan carries its horizon: inputs (the first is the control), and the box every
       predicted state is in. */
    if (plan.inputs[0][0] != plan.a_s || plan.inputs[0][1] != plan.a_d) {
      printf("FAIL: step %d: inputs[0] is not the control\n", k);
      return 1;
    }
    for (int j = 0; j < ROCMPC_HORIZON; ++j) {
      const float *b = plan.output_box[j];
      const RocmpcState *z = &plan.states[j];
      if (z->s < b[0] - 1e-2f || z->s > b[1] + 1e-2f || z->d < b[2] - 1e-2f || z->d > b[3] + 1e-2f) {
        printf("FAIL: step %d: state %d (%.3f, %.3f) outside its box [%.3f, %.3f] x [%.3f, %.3f]\n",
               k, j, z->s, z->d, b[0], b[1], b[2], b[3]);
        return 1;
      }
    }
    RocmpcState *x = &scene.ego;
    step(x, &plan, ts);
    if (x->d > max_d) max_d = x->d;
    float ds = fabsf(x->s - 150.0f) - 0.5f * (4.30f + 4.57f);
    float dd = fabsf(x->d - 1.5f) - 0.5f * (1.67f + 1.84f);
    float gap = ds > dd ? ds : dd;
    if (gap < min_gap) min_gap = gap;
  }
  printf("steered %d steps, van passed on its left in %d, fallbacks %d, max d %.3f m, min gap %.3f m, final d %.3f m\n", steered, passed_left, fallbacks, max_d, min_gap, scene.ego.d);
  if (fallbacks != 0 || steered < 10 || passed_left < 10 || min_gap <= 0.0f || max_d < 3.0f || fabsf(scene.ego.d - 1.5f) > 0.1f) {
    printf("FAIL: closed loop\n");
    return 1;
  }
  /* One bad track does not stop the car: for ROCMPC_HOLD_STEPS steps the obstacle is
     planned around its last valid track, flagged; then the scene is refused naming it. */
  scene.obstacles[0].state.vs = NAN;
  for (unsigned k = 1; k <= ROCMPC_HOLD_STEPS; ++k) {
    scene.time_ns += ts_ns;
    if (rocmpc_plan(&planner, &scene, &plan) != RocmpcError_Ok || plan.held_obstacles != 1u) {
      printf("FAIL: bad obstacle %u step(s) after its last valid track not held (held %u)\n", k, plan.held_obstacles);
      return 1;
    }
  }
  scene.time_ns += ts_ns;
  if (rocmpc_plan(&planner, &scene, &plan) != RocmpcError_NonFinite || plan.error_field != 103) {
    printf("FAIL: NaN obstacle speed past the hold not refused as field 103 (got field %u)\n", plan.error_field);
    return 1;
  }
  /* Every input error code, each from a fresh planner and a scene spoiled in one place. */
  RocmpcScene good = scene;
  good.time_ns = 0;
  good.ego = (RocmpcState){.s = 0.0f, .vs = v0, .d = 1.5f, .vd = 0.0f};
  good.obstacles[0].state = (RocmpcState){.s = 150.0f, .vs = 0.0f, .d = 1.5f, .vd = 0.0f};
  struct { const char *what; RocmpcError want; uint32_t field; } cases[] = {
    {"ego speed 500 m/s", RocmpcError_OutOfRange, 3},
    {"9 obstacles", RocmpcError_TooManyObstacles, 0},
    {"one lane 1 m wide", RocmpcError_RoadTooNarrow, 0},
    {"ego 1 m off the road", RocmpcError_EgoOffRoad, 0},
    {"obstacle 0 on the host", RocmpcError_ObstacleOverlapsHost, 0},
    {"the same time twice", RocmpcError_TimeNotIncreasing, 0},
    {"5 curvature points", RocmpcError_OutOfRange, 14},
    {"curvature points 50 m then 40 m ahead", RocmpcError_OutOfRange, 15},
    {"a NaN curvature ahead", RocmpcError_NonFinite, 16},
  };
  for (unsigned i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
    if (rocmpc_init(&planner) != RocmpcError_Ok) {
      printf("FAIL: init for case %u\n", i);
      return 1;
    }
    RocmpcScene bad = good;
    switch (i) {
      case 0: bad.ego.vs = 500.0f; break;
      case 1: bad.obstacle_count = ROCMPC_MAX_OBSTACLES + 1; break;
      case 2: bad.lanes = 1; bad.lane_width = 1.0f; break;
      case 3: bad.ego.d = -1.0f; break;
      case 4: bad.obstacles[0].state.s = 1.0f; break;
      case 5:
        if (rocmpc_plan(&planner, &good, &plan) != RocmpcError_Ok) {
          printf("FAIL: the good scene of case %u\n", i);
          return 1;
        }
        break;
      case 6: bad.curvature_points = ROCMPC_CURVATURE_POINTS + 1; break;
      case 7:
        bad.curvature_points = 2;
        bad.curvature_distance[0] = 50.0f;
        bad.curvature_distance[1] = 40.0f;
        break;
      case 8:
        bad.curvature_points = 1;
        bad.curvature_distance[0] = 50.0f;
        bad.curvature_ahead[0] = NAN;
        break;
    }
    RocmpcError e = rocmpc_plan(&planner, &bad, &plan);
    if (e != cases[i].want || plan.error_field != cases[i].field) {
      printf("FAIL: %s: error %d field %u, expected %d field %u\n", cases[i].what, (int)e, plan.error_field, (int)cases[i].want, cases[i].field);
      return 1;
    }
  }
  /* Settings: the paper's, then each field out of its range refused with its number, the
     planner left as it was. */
  RocmpcSettings set;
  uint32_t bad = 99;
  if (rocmpc_settings_paper(NULL) != RocmpcError_NullPointer ||
      rocmpc_init_with(NULL, &set, &bad) != RocmpcError_NullPointer ||
      rocmpc_init_with(&planner, NULL, &bad) != RocmpcError_NullPointer ||
      rocmpc_reset_from(NULL, 0.0f, 0.0f, 0, &bad) != RocmpcError_NullPointer) {
    printf("FAIL: a NULL pointer not refused by the settings functions\n");
    return 1;
  }
  if (rocmpc_settings_paper(&set) != RocmpcError_Ok || set.ts != 0.25f || set.host_length != 4.30f) {
    printf("FAIL: the paper's settings (ts %f, length %f)\n", set.ts, set.host_length);
    return 1;
  }
  for (uint32_t field = 1; field <= 10; ++field) {
    RocmpcSettings wrong = set;
    float *f = &wrong.ts + (field - 1); /* ten floats in field order */
    *f = field == 8 ? wrong.braking_limit + 1.0f : -1.0f;
    bad = 99;
    if (rocmpc_init_with(&planner, &wrong, &bad) != RocmpcError_BadSettings || bad != field) {
      printf("FAIL: setting %u out of range not refused naming it (field %u)\n", field, bad);
      return 1;
    }
    *f = NAN;
    if (rocmpc_init_with(&planner, &wrong, NULL) != RocmpcError_BadSettings) {
      printf("FAIL: setting %u NaN accepted\n", field);
      return 1;
    }
  }
  /* A 6 m host steers past the van as the 4.3 m one did; its footprint is the one planned. */
  set.host_length = 6.0f;
  if (rocmpc_init_with(&planner, &set, &bad) != RocmpcError_Ok || bad != 0) {
    printf("FAIL: init_with a 6 m host (field %u)\n", bad);
    return 1;
  }
  scene = good;
  min_gap = 1e9f;
  for (int k = 0; k < 120; ++k) {
    scene.time_ns = (uint64_t)k * ts_ns;
    if (rocmpc_plan(&planner, &scene, &plan) != RocmpcError_Ok || plan.fallback != 0) {
      printf("FAIL: 6 m host, step %d\n", k);
      return 1;
    }
    RocmpcState *x = &scene.ego;
    step(x, &plan, ts);
    float ds = fabsf(x->s - 150.0f) - 0.5f * (6.0f + 4.57f);
    float dd = fabsf(x->d - 1.5f) - 0.5f * (1.67f + 1.84f);
    float gap = ds > dd ? ds : dd;
    if (gap < min_gap) min_gap = gap;
  }
  if (min_gap <= 0.0f) {
    printf("FAIL: the 6 m host touched the van (%.3f m)\n", min_gap);
    return 1;
  }
  /* reset_from: 1.5 m/s^2 to the left applied since the last plan's time (the host is
     cruising in its lane, its last plan's a_d about 0); the next plan starts within one
     step's lateral jerk (4 m/s^3 x 0.25 s) of it, not of the last plan's control. */
  uint64_t now = scene.time_ns;
  if (rocmpc_reset_from(&planner, 0.0f, 1.5f, now, &bad) != RocmpcError_Ok || bad != 0) {
    printf("FAIL: reset_from\n");
    return 1;
  }
  scene.time_ns = now + ts_ns;
  if (rocmpc_plan(&planner, &scene, &plan) != RocmpcError_Ok || plan.a_d < 1.5f - 4.0f * ts - 1e-3f) {
    printf("FAIL: the plan after reset_from(a_d 1.5) commands a_d %f\n", plan.a_d);
    return 1;
  }
  if (rocmpc_reset_from(&planner, NAN, 0.0f, now, &bad) != RocmpcError_NonFinite || bad != 11 ||
      rocmpc_reset_from(&planner, 0.0f, 30.0f, now, &bad) != RocmpcError_OutOfRange || bad != 12) {
    printf("FAIL: a bad applied control not refused naming it (field %u)\n", bad);
    return 1;
  }
  /* Forecasts: a NULL array with a count, and more forecasts than obstacles can be, are
     refused; a forecast at the van's own constant velocity plans as none does; one with a
     NaN point is not used, flagged in forecast_refused, and the plan is the same. */
  RocmpcForecast fc[ROCMPC_MAX_OBSTACLES + 1];
  memset(fc, 0, sizeof fc);
  fc[0].id = good.obstacles[0].id;
  for (int k = 0; k < ROCMPC_HORIZON; ++k) {
    fc[0].s[k] = good.obstacles[0].state.s + good.obstacles[0].state.vs * (float)(k + 1) * ts;
    fc[0].d[k] = good.obstacles[0].state.d;
  }
  RocmpcPlan without;
  if (rocmpc_init(&planner) != RocmpcError_Ok || rocmpc_plan(&planner, &good, &without) != RocmpcError_Ok) {
    printf("FAIL: the plan without a forecast\n");
    return 1;
  }
  if (rocmpc_init(&planner) != RocmpcError_Ok ||
      rocmpc_plan_forecast(&planner, &good, NULL, 1, &plan) != RocmpcError_NullPointer ||
      rocmpc_plan_forecast(&planner, &good, fc, ROCMPC_MAX_OBSTACLES + 1, &plan) != RocmpcError_TooManyObstacles) {
    printf("FAIL: a NULL or oversized forecast array not refused\n");
    return 1;
  }
  for (int bad_point = 0; bad_point < 2; ++bad_point) {
    if (bad_point) fc[0].s[3] = NAN;
    if (rocmpc_init(&planner) != RocmpcError_Ok ||
        rocmpc_plan_forecast(&planner, &good, fc, 1, &plan) != RocmpcError_Ok ||
        plan.forecast_refused != (uint32_t)bad_point || fabsf(plan.a_s - without.a_s) > 1e-3f ||
        plan.decision != without.decision) {
      printf("FAIL: forecast (NaN point %d): refused %u, a_s %f against %f\n", bad_point,
             plan.forecast_refused, plan.a_s, without.a_s);
      return 1;
    }
  }
  /* The extent: zeros (above) stand for the van's own size; a negative width at one step
     refuses the forecast, flagged, and the van is predicted as without one. */
  fc[0].s[3] = good.obstacles[0].state.s + good.obstacles[0].state.vs * 4.0f * ts;
  fc[0].width[5] = -1.0f;
  if (rocmpc_init(&planner) != RocmpcError_Ok ||
      rocmpc_plan_forecast(&planner, &good, fc, 1, &plan) != RocmpcError_Ok ||
      plan.forecast_refused != 1u || fabsf(plan.a_s - without.a_s) > 1e-3f) {
    printf("FAIL: forecast with a negative width: refused %u\n", plan.forecast_refused);
    return 1;
  }
  /* safe_stop: from 80 km/h with the host drifting left at 0.5 m/s and nothing applied, the
     stop brakes within one step's longitudinal jerk (20 m/s^3 x 0.25 s), keeps braking
     along the horizon, and damps the drift; NaN gives zeros, never NaN. */
  RocmpcState moving = {.s = 0.0f, .vs = v0, .d = 1.5f, .vd = 0.5f};
  if (rocmpc_safe_stop(NULL, &moving, 0.0f, 0.0f, ts, 0.0f, &plan) != RocmpcError_NullPointer ||
      rocmpc_safe_stop(&planner, NULL, 0.0f, 0.0f, ts, 0.0f, &plan) != RocmpcError_NullPointer ||
      rocmpc_safe_stop(&planner, &moving, 0.0f, 0.0f, ts, 0.0f, NULL) != RocmpcError_NullPointer) {
    printf("FAIL: a NULL pointer not refused by rocmpc_safe_stop\n");
    return 1;
  }
  if (rocmpc_safe_stop(&planner, &moving, 0.0f, 0.0f, ts, 0.0f, &plan) != RocmpcError_Ok ||
      plan.fallback != 1 || plan.decision != 2 || !(plan.a_s < 0.0f) || plan.a_s < -5.0f - 1e-3f ||
      !(plan.states[ROCMPC_HORIZON - 1].vs < plan.states[0].vs) ||
      !(fabsf(plan.states[ROCMPC_HORIZON - 1].vd) < 0.5f)) {
    printf("FAIL: safe stop a_s %f, speed %f -> %f, lateral speed at the end %f\n", plan.a_s,
           plan.states[0].vs, plan.states[ROCMPC_HORIZON - 1].vs, plan.states[ROCMPC_HORIZON - 1].vd);
    return 1;
  }
  moving.vs = NAN;
  if (rocmpc_safe_stop(&planner, &moving, 0.0f, 0.0f, ts, 0.0f, &plan) != RocmpcError_Ok ||
      isnan(plan.a_s) || isnan(plan.a_d)) {
    printf("FAIL: a NaN state gave a NaN stop\n");
    return 1;
  }
  printf("PASS\n");
  return 0;
}
