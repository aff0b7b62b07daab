/* test_plan.c - plan files: defaults, every error path with file:line,
 * direction checks against the rig, ordering, save/load round trip. */
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "util/log.h"
#include "ogm_err.h"
#include "rig/plan.h"
#include "rig/rig.h"
#include "../check.h"

static char tmpdir[] = "/tmp/test_plan_XXXXXX";
static char logbuf[8192];

/* Write text to tmpdir/name; returns the path (static). */
static const char *write_file(const char *name, const char *text)
{
	static char path[512];
	FILE *f;

	snprintf(path, sizeof path, "%s/%s", tmpdir, name);
	f = fopen(path, "w");
	fputs(text, f);
	fclose(f);
	return path;
}

/* Run plan_load (+ plan_check with rig r if not NULL) with stderr
 * captured into logbuf. */
static int load_captured(struct plan *p, const char *path, const struct rig *r)
{
	char lp[512];
	int saved = dup(2), err;
	FILE *f;
	size_t n;

	snprintf(lp, sizeof lp, "%s/log", tmpdir);
	fflush(stderr);
	f = freopen(lp, "w", stderr);
	(void)f;
	err = plan_load(p, path);
	if (!err && r)
		err = plan_check(p, r, 0, 0);
	fflush(stderr);
	dup2(saved, 2);
	close(saved);
	f = fopen(lp, "r");
	n = fread(logbuf, 1, sizeof logbuf - 1, f);
	logbuf[n] = 0;
	fclose(f);
	return err;
}

/* The plan at text must fail with err and a message naming line. */
static void expect_error(const char *name, const char *text, int want, int line,
                         const char *words, const struct rig *r)
{
	struct plan p;
	char where[600];
	const char *path = write_file(name, text);
	int err = load_captured(&p, path, r);

	snprintf(where, sizeof where, "%s:%d:", path, line);
	if (err != want || !strstr(logbuf, where) ||
	    (words && !strstr(logbuf, words))) {
		printf("%s: got %s, want %s at %s with '%s'; log:\n%s\n", name,
		       ogm_errname(err), ogm_errname(want), where,
		       words ? words : "", logbuf);
		check_failures++;
	}
	plan_clear(&p);
}

static void test_defaults(void)
{
	struct plan p;
	struct rig r;

	CHECK(plan_defaults(&p) == OGM_OK);
	rig_defaults(&r);
	CHECK(p.ndirs == 648);
	CHECK(p.nexposures == 6);
	CHECK(p.exposure_us[0] == 2500 && p.exposure_us[5] == 15000000);
	CHECK(fabs(plan_bracket_s(&p) - 20.9475) < 1e-9);
	CHECK(!p.adaptive && p.target_snr == 100 && p.adaptive_floor == 1);
	CHECK(p.roi_w == 512 && p.roi_h == 512);
	CHECK(p.dirs[0].theta_deg == 0 && p.dirs[0].phi_deg == 0);
	CHECK(p.dirs[647].theta_deg == 80 && p.dirs[647].phi_deg == 315);
	CHECK(plan_passes_effective(p.passes) ==
	      (1u << PLAN_PASS_DARK | 1u << PLAN_PASS_SAMPLE |
	       1u << PLAN_PASS_WHITE));
	/* The default rig (collision off) accepts the paper's plan. */
	CHECK(plan_check(&p, &r, 0, 0) == OGM_OK);
	CHECK(p.ndirs == 648);
	plan_clear(&p);
}

static void test_file(void)
{
	struct plan p;
	const char *path =
	        write_file("good.yaml",
	                   "sample: cotton-blue\n"
	                   "camera: {uri: sim, roi: [64, 32], trigger: pulse}\n"
	                   "directions:\n"
	                   "  theta: {from: 10, to: 30, step: 10}\n"
	                   "  phi: {from: 0, to: 90, step: 90}\n"
	                   "exposures: [1/400, 0.5, 2]\n"
	                   "passes: [dark, sample, crossed]\n"
	                   "polarizer: {crossed_deg: 85}\n"
	                   "stage_deg: 12.5\n"
	                   "adaptive: {enabled: true, floor: 0.25}\n");

	CHECK(load_captured(&p, path, NULL) == OGM_OK);
	CHECK(!strcmp(p.sample, "cotton-blue"));
	CHECK(p.roi_w == 64 && p.roi_h == 32 && p.trigger_level == 0);
	CHECK(p.ndirs == 6);
	CHECK(p.dirs[1].theta_deg == 10 && p.dirs[1].phi_deg == 90);
	CHECK(p.dirs[5].theta_deg == 30 && p.dirs[5].phi_deg == 90);
	CHECK(p.nexposures == 3 && p.exposure_us[0] == 2500 &&
	      p.exposure_us[1] == 500000 && p.exposure_us[2] == 2000000);
	CHECK(p.crossed_deg == 85 && p.stage_deg == 12.5);
	CHECK(p.adaptive && p.adaptive_floor == 0.25);
	CHECK(plan_passes_effective(p.passes) ==
	      (1u << PLAN_PASS_DARK | 1u << PLAN_PASS_SAMPLE |
	       1u << PLAN_PASS_WHITE | 1u << PLAN_PASS_CROSSED |
	       1u << PLAN_PASS_WHITE_CROSSED));
	/* Save and load back: the same plan. */
	{
		struct plan q;
		char sp[512];
		snprintf(sp, sizeof sp, "%s/saved.yaml", tmpdir);
		CHECK(plan_save(&p, sp) == OGM_OK);
		CHECK(load_captured(&q, sp, NULL) == OGM_OK);
		CHECK(q.ndirs == p.ndirs && q.nexposures == p.nexposures);
		CHECK(!memcmp(q.exposure_us, p.exposure_us,
		              sizeof p.exposure_us));
		for (size_t i = 0; i < p.ndirs && i < q.ndirs; i++)
			CHECK(q.dirs[i].theta_deg == p.dirs[i].theta_deg &&
			      q.dirs[i].phi_deg == p.dirs[i].phi_deg);
		CHECK(q.passes == p.passes && q.roi_w == 64 &&
		      q.trigger_level == 0 && q.crossed_deg == 85 &&
		      !strcmp(q.sample, p.sample) && q.stage_deg == 12.5);
		CHECK(q.adaptive && q.adaptive_floor == 0.25 &&
		      q.target_snr == 100);
		plan_clear(&q);
	}
	plan_clear(&p);
	/* trigger: software survives a save (it is not "pulse"). */
	CHECK(load_captured(
	              &p,
	              write_file("soft.yaml", "camera: {trigger: software}\n"),
	              NULL) == OGM_OK);
	CHECK(p.trigger_software && !p.trigger_level);
	{
		struct plan q;
		char sp[512];
		snprintf(sp, sizeof sp, "%s/saved-soft.yaml", tmpdir);
		CHECK(plan_save(&p, sp) == OGM_OK);
		CHECK(load_captured(&q, sp, NULL) == OGM_OK);
		CHECK(q.trigger_software && !q.trigger_level);
		plan_clear(&q);
	}
	plan_clear(&p);
	/* A user's text with quotes, a backslash and a tab, and camera
	 * controls, survive a save as they were. */
	CHECK(load_captured(
	              &p,
	              write_file("quote.yaml",
	                         "sample: 'silk \"red\" 2\\b\tc'\n"
	                         "camera: {uri: 'v4l2:/dev/v\"0', controls: "
	                         "{f-number: f/8, capturetarget: Memory card, "
	                         "iso: 200}}\n"),
	              NULL) == OGM_OK);
	CHECK(!strcmp(p.sample, "silk \"red\" 2\\b\tc"));
	CHECK(p.ncontrols == 3 &&
	      !strcmp(p.controls[1].name, "capturetarget") &&
	      !strcmp(p.controls[1].value, "Memory card") &&
	      !strcmp(p.controls[2].value, "200"));
	{
		struct plan q;
		char sp[512];
		snprintf(sp, sizeof sp, "%s/saved-quote.yaml", tmpdir);
		CHECK(plan_save(&p, sp) == OGM_OK);
		CHECK(load_captured(&q, sp, NULL) == OGM_OK);
		CHECK(!strcmp(q.sample, p.sample) &&
		      !strcmp(q.camera, "v4l2:/dev/v\"0"));
		CHECK(q.ncontrols == 3 &&
		      !strcmp(q.controls[0].name, "f-number") &&
		      !strcmp(q.controls[0].value, "f/8") &&
		      !strcmp(q.controls[1].value, "Memory card"));
		plan_clear(&q);
	}
	plan_clear(&p);
	/* An empty file is the default plan. */
	CHECK(load_captured(&p, write_file("empty.yaml", ""), NULL) == OGM_OK);
	CHECK(p.ndirs == 648);
	plan_clear(&p);
}

/* camera.profile: relative to the plan's folder, absolute in a saved
 * plan, empty refused. */
static void test_profile(void)
{
	struct plan p, q;
	char want[600], sp[512], abs[PATH_MAX];
	const char *path;

	write_file("cam.json", "{}");
	path = write_file("prof.yaml", "camera: {profile: cam.json}\n");
	CHECK(load_captured(&p, path, NULL) == OGM_OK);
	snprintf(want, sizeof want, "%s/cam.json", tmpdir);
	CHECK(!strcmp(p.profile, want), "profile path %s", p.profile);
	snprintf(sp, sizeof sp, "%s/sub", tmpdir);
	CHECK(mkdir(sp, 0777) == 0);
	snprintf(sp, sizeof sp, "%s/sub/saved.yaml", tmpdir);
	CHECK(plan_save(&p, sp) == OGM_OK);
	CHECK(load_captured(&q, sp, NULL) == OGM_OK);
	CHECK(realpath(want, abs) && !strcmp(q.profile, abs),
	      "saved profile path %s", q.profile);
	plan_clear(&q);
	plan_clear(&p);
	CHECK(load_captured(&p, write_file("noprof.yaml", ""), NULL) ==
	              OGM_OK &&
	      p.profile[0] == 0);
	plan_clear(&p);
	expect_error("prof_empty.yaml", "camera:\n  profile: \"\"\n",
	             OGM_ERR_PARSE, 2, "empty path", NULL);
	expect_error("prof_type.yaml", "camera:\n  profile: [a]\n",
	             OGM_ERR_PARSE, 2, "camera profile", NULL);
	expect_error("prof_key.yaml", "camera:\n  profiles: a.json\n",
	             OGM_ERR_PARSE, 2, "profiles", NULL);
}

static void test_errors(void)
{
	struct rig r;

	{
		struct plan p;
		CHECK(load_captured(&p, "/nonexistent/plan.yaml", NULL) ==
		      OGM_ERR_NOT_FOUND);
		CHECK(strstr(logbuf, "/nonexistent/plan.yaml") != NULL);
		plan_clear(&p);
	}
	expect_error("malformed.yaml", "sample: a\ncamera: {uri: sim\n",
	             OGM_ERR_PARSE, 3, "malformed YAML", NULL);
	expect_error("tab.yaml", "sample: a\n\tstage_deg: 3\n", OGM_ERR_PARSE,
	             2, "malformed YAML", NULL);
	expect_error("unknown.yaml", "sample: a\nexposure: [1]\n",
	             OGM_ERR_PARSE, 2, "unknown key 'exposure'", NULL);
	expect_error("unknown2.yaml", "camera:\n  uri: sim\n  rio: [1, 2]\n",
	             OGM_ERR_PARSE, 3, "unknown key 'rio' in camera", NULL);
	expect_error("notmap.yaml", "- a\n- b\n", OGM_ERR_PARSE, 1,
	             "must be a mapping", NULL);
	expect_error("type.yaml", "stage_deg: left\n", OGM_ERR_PARSE, 1,
	             "stage_deg must be a number", NULL);
	expect_error("quoted.yaml", "stage_deg: \"12\"\n", OGM_ERR_PARSE, 1,
	             "stage_deg must be a number", NULL);
	/* strtod alone reads hexadecimal: 0x10 would be 16 degrees */
	expect_error("hex.yaml", "stage_deg: 0x10\n", OGM_ERR_PARSE, 1,
	             "stage_deg must be a number", NULL);
	expect_error("nan.yaml", "stage_deg: nan\n", OGM_ERR_PARSE, 1,
	             "stage_deg must be a number", NULL);
	/* an exposure as A/B: both numbers, the time within 1 us..1 h */
	expect_error("expinf.yaml", "exposures: [inf/1]\n", OGM_ERR_PARSE, 1,
	             "exposure must be a number or A/B", NULL);
	expect_error("exphex.yaml", "exposures: [0x10/2]\n", OGM_ERR_PARSE, 1,
	             "exposure must be a number or A/B", NULL);
	expect_error("explong.yaml", "exposures: [100000/1]\n", OGM_ERR_RANGE,
	             1, "outside", NULL);
	expect_error("range.yaml", "\n\nstage_deg: 400\n", OGM_ERR_RANGE, 3,
	             "outside", NULL);
	expect_error("floor.yaml", "adaptive:\n  floor: 1.5\n", OGM_ERR_RANGE,
	             2, "floor", NULL);
	expect_error("roi.yaml", "camera: {roi: [64]}\n", OGM_ERR_PARSE, 1,
	             "roi is [width, height]", NULL);
	expect_error("roi0.yaml", "camera:\n  roi: [0, 64]\n", OGM_ERR_RANGE, 2,
	             "roi width", NULL);
	expect_error("ctl.yaml", "camera: {controls: [iso]}\n", OGM_ERR_PARSE,
	             1, "camera controls must be a mapping", NULL);
	expect_error("ctl2.yaml", "camera: {controls: {iso: 1, iso: 2}}\n",
	             OGM_ERR_PARSE, 1, "duplicate key 'iso'", NULL);
	expect_error("trig.yaml", "camera: {trigger: soft}\n", OGM_ERR_PARSE, 1,
	             "level, pulse or software", NULL);
	expect_error("exp.yaml", "exposures: [1/400, -1]\n", OGM_ERR_RANGE, 1,
	             "exposure", NULL);
	expect_error("exp2.yaml", "exposures: [1/0]\n", OGM_ERR_RANGE, 1,
	             "outside 1e-06..3600 s", NULL);
	expect_error("exp3.yaml", "exposures: []\n", OGM_ERR_PARSE, 1,
	             "exposures must be a list", NULL);
	expect_error("exp4.yaml", "exposures:\n  - 0.5\n  - 1/2\n",
	             OGM_ERR_PARSE, 3, "twice", NULL);
	expect_error("pass.yaml", "passes: [dark, sampel]\n", OGM_ERR_PARSE, 1,
	             "unknown pass 'sampel'", NULL);
	expect_error("pass2.yaml", "passes:\n  - sample\n", OGM_ERR_PARSE, 2,
	             "dark is required", NULL);
	expect_error("pass3.yaml", "passes: [dark, sample, sample]\n",
	             OGM_ERR_PARSE, 1, "twice", NULL);
	expect_error("dirs.yaml", "directions:\n  - [10, 0]\n  - [10]\n",
	             OGM_ERR_PARSE, 3, "[theta, phi]", NULL);
	expect_error("dirs2.yaml", "directions:\n  - [10, 0]\n  - [10, 0]\n",
	             OGM_ERR_PARSE, 3, "already on line 2", NULL);
	expect_error("dirs3.yaml", "directions:\n  - [95, 0]\n", OGM_ERR_RANGE,
	             2, "theta", NULL);
	expect_error("dirs4.yaml", "directions:\n  theta: {from: 20, to: 10}\n",
	             OGM_ERR_RANGE, 2, "below from", NULL);
	expect_error("dirs5.yaml", "directions:\n  theta: {from: 0, step: 1}\n",
	             OGM_ERR_PARSE, 2, "needs from and to", NULL);
	expect_error("dirs6.yaml",
	             "directions:\n  theta: {from: 0, to: 1, stp: 1}\n",
	             OGM_ERR_PARSE, 2, "unknown key 'stp'", NULL);
	expect_error("bool.yaml", "adaptive: {enabled: maybe}\n", OGM_ERR_PARSE,
	             1, "true or false", NULL);
	/* Strict YAML: what libyaml accepts but a plan must not hold. The
	 * first three were accepted before (the first key won). */
	expect_error("dup.yaml", "sample: a\nstage_deg: 3\nsample: b\n",
	             OGM_ERR_PARSE, 3,
	             "duplicate key 'sample' (first at line 1)", NULL);
	expect_error("dup2.yaml",
	             "camera:\n  uri: sim\n  roi: [8, 8]\n  uri: x\n",
	             OGM_ERR_PARSE, 4, "duplicate key 'uri' (first at line 2)",
	             NULL);
	expect_error("dup3.yaml", "adaptive: {enabled: true, enabled: false}\n",
	             OGM_ERR_PARSE, 1, "duplicate key 'enabled'", NULL);
	expect_error("multi.yaml", "sample: a\n---\nsample: b\n", OGM_ERR_PARSE,
	             2, "second YAML document", NULL);
	expect_error("multi2.yaml", "---\nsample: a\n...\n---\n", OGM_ERR_PARSE,
	             4, "second YAML document", NULL);
	expect_error("tag.yaml", "sample: !!str a\n", OGM_ERR_PARSE, 1,
	             "tags ('tag:yaml.org,2002:str')", NULL);
	expect_error("tag2.yaml", "camera: !cam {uri: sim}\n", OGM_ERR_PARSE, 1,
	             "tags ('!cam')", NULL);
	expect_error("anchor.yaml", "camera: &c {uri: sim}\nwhite: *c\n",
	             OGM_ERR_PARSE, 1, "anchors ('&c')", NULL);
	expect_error("complexkey.yaml", "? [a, b]\n: 1\n", OGM_ERR_PARSE, 1,
	             "a key must be a plain word, not a list", NULL);
	expect_error("deep.yaml",
	             "camera: {a: {b: {c: {d: {e: {f: {g: {h: {i: {j: {k: "
	             "[[[[[[[[[[[[[[[[[[[[[[[[1]]]]]]]]]]]]]]]]]]]]]]]}}}}}}}}}"
	             "}}}\n",
	             OGM_ERR_PARSE, 1, "nested deeper than 32 levels", NULL);
	{
		/* A million open brackets: refused at level 33, at once. */
		size_t n = 1000000;
		char *deep = malloc(n + 2);
		CHECK(deep != NULL);
		memset(deep, '[', n);
		deep[n] = '\n';
		deep[n + 1] = 0;
		struct timespec t0, t1;
		clock_gettime(CLOCK_MONOTONIC, &t0);
		expect_error("deep2.yaml", deep, OGM_ERR_PARSE, 1,
		             "nested deeper than 32 levels", NULL);
		clock_gettime(CLOCK_MONOTONIC, &t1);
		double s = (double)(t1.tv_sec - t0.tv_sec) +
		           (double)(t1.tv_nsec - t0.tv_nsec) * 1e-9;
		CHECK(s < 2.0);
		free(deep);
	}
	/* Against the rig: unreachable and colliding directions. */
	rig_defaults(&r);
	expect_error("reach.yaml", "directions:\n  - [10, 0]\n  - [86, 90]\n",
	             OGM_ERR_SOFT_LIMIT, 3, "unreachable", &r);
	expect_error("reach2.yaml",
	             "directions:\n  - [10, 0]\n  - [10, 0]\n"
	             "  - [20, 355]\n",
	             OGM_ERR_PARSE, 3, "already", &r);
	expect_error("reach3.yaml", "directions:\n\n  - [20, 355]\n",
	             OGM_ERR_SOFT_LIMIT, 3, "azimuth", &r);
	r.collision_deg = 5;
	expect_error("collide.yaml", "directions:\n  - [40, 0]\n  - [14, 2]\n",
	             OGM_ERR_COLLISION, 3, "collides with the camera", &r);
	expect_error("collide_grid.yaml",
	             "sample: x\ndirections:\n  theta: {from: 0, to: 80}\n",
	             OGM_ERR_COLLISION, 3, "collides", &r);
	{
		/* skip_colliding leaves them out, counted exactly. */
		struct plan p;
		const char *path = write_file(
		        "skip.yaml", "directions:\n  theta: {from: 0, to: 80}\n"
		                     "  skip_colliding: true\n");
		CHECK(load_captured(&p, path, &r) == OGM_OK);
		/* Count the survivors from the geometry independently. */
		size_t want = 0;
		for (int t = 0; t <= 80; t++)
			for (int ph = 0; ph <= 315; ph += 45)
				want += rig_light_camera_angle(&r, t, ph, 15) >=
				        5 - 1e-9; /* the limit itself is allowed */
		if (p.ndirs != want)
			printf("skip: %zu kept, %zu expected\n", p.ndirs, want);
		CHECK(p.ndirs == want);
		CHECK(want < 648 && want > 600);
		CHECK(strstr(logbuf, "left out") != NULL);
		/* The order routes around the camera: no move passes it
		 * (the serpentine alone would cross it at phi 0), for a few
		 * seconds more travel than without the rule. */
		size_t *o = malloc(p.ndirs * sizeof *o);
		double cost, naive;
		CHECK(plan_order(&p, &r, o, &cost, &naive) == OGM_OK);
		CHECK(plan_check_paths(&p, &r, o) == OGM_OK);
		CHECK(cost < 102.4 * 1.1);
		free(o);
		plan_clear(&p);
	}
	{
		/* An explicit list whose own order crosses the camera. */
		struct plan p;
		size_t o[3] = {0, 1, 2};
		const char *path =
		        write_file("cross.yaml", "directions:\n  - [10, 0]\n  "
		                                 "- [20, 0]\n  - [30, 90]\n");
		CHECK(load_captured(&p, path, &r) == OGM_OK);
		CHECK(plan_check_paths(&p, &r, o) == OGM_ERR_COLLISION);
		plan_clear(&p);
	}
}

static void test_geometry(void)
{
	struct rig r;
	double where;

	rig_defaults(&r);
	CHECK(fabs(rig_light_camera_angle(&r, 15, 0, 15)) < 1e-6);
	CHECK(fabs(rig_light_camera_angle(&r, 15, 180, 15) - 30) < 1e-9);
	CHECK(fabs(rig_light_camera_angle(&r, 0, 77, 15) - 15) < 1e-9);
	CHECK(rig_deg_to_steps(&r, OGM_AXIS_LIGHT_EL, 1) == 44);
	CHECK(rig_deg_to_steps(&r, OGM_AXIS_LIGHT_EL, 90) == 4000);
	CHECK(rig_check_limit(&r, OGM_AXIS_LIGHT_EL, 85) == OGM_OK);
	CHECK(rig_check_limit(&r, OGM_AXIS_LIGHT_EL, 85.1) ==
	      OGM_ERR_SOFT_LIMIT);
	/* Collision off: every path is fine. */
	CHECK(rig_check_path(&r, 10, 0, 15, 20, 0, 15, NULL) == OGM_OK);
	r.collision_deg = 5;
	/* Passing through the camera's direction. */
	CHECK(rig_check_path(&r, 10, 0, 15, 20, 0, 15, &where) ==
	      OGM_ERR_COLLISION);
	CHECK(where < 0.2);
	/* Along phi 180, far from the camera. */
	CHECK(rig_check_path(&r, 10, 180, 15, 20, 180, 15, &where) == OGM_OK);
	CHECK(fabs(where - 25) < 1e-6);
	/* Trapezoid: 4000 steps at 4000 steps/s, 8000 steps/s^2: 1.5 s. */
	CHECK(fabs(rig_move_time_s(&r, OGM_AXIS_LIGHT_EL, 4000) - 1.5) < 1e-9);
	/* Triangle: 200 steps: 2 * sqrt(200 / 8000). */
	CHECK(fabs(rig_move_time_s(&r, OGM_AXIS_LIGHT_EL, -200) -
	           2 * sqrt(0.025)) < 1e-9);
}

static void test_order(void)
{
	struct plan p;
	struct rig r;
	size_t *o;
	double cost, naive, check = 0;
	struct plan_dir at = {0, 0, 0};
	unsigned char *seen;

	rig_defaults(&r);
	CHECK(plan_defaults(&p) == OGM_OK);
	o = malloc(p.ndirs * sizeof *o);
	seen = calloc(p.ndirs, 1);
	CHECK(plan_order(&p, &r, o, &cost, &naive) == OGM_OK);
	/* A permutation. */
	for (size_t i = 0; i < p.ndirs; i++) {
		CHECK(o[i] < p.ndirs && !seen[o[i]]);
		seen[o[i]] = 1;
		check += plan_travel_s(&r, &at, &p.dirs[o[i]]);
		at = p.dirs[o[i]];
	}
	CHECK(fabs(check - cost) < 1e-6);
	/* The theta-major plan order swings phi 315 deg per theta step: the
	 * serpentine needs 647 short steps and 7 phi steps. */
	CHECK(naive > 3 * cost);
	/* Lower bound: 648 - 8 one-degree theta steps + 7 45-degree phi
	 * steps (each a triangle move). */
	double lb = 640 * rig_move_time_s(&r, OGM_AXIS_LIGHT_EL, 44.44) +
	            7 * rig_move_time_s(&r, OGM_AXIS_LIGHT_AZ, 2000);
	CHECK(cost <= lb * 1.02);
	printf("order: %.1f s travel (plan order %.1f s, bound %.1f s)\n", cost,
	       naive, lb);
	free(o);
	free(seen);
	plan_clear(&p);
}

int main(void)
{
	if (!mkdtemp(tmpdir))
		return 1;
	log_set_level(LOG_INFO);
	test_defaults();
	test_file();
	test_profile();
	test_errors();
	test_geometry();
	test_order();
	char cmd[600];
	snprintf(cmd, sizeof cmd, "rm -rf %s", tmpdir);
	if (system(cmd) != 0)
		check_failures++;
	return check_report();
}
