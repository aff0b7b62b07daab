/* test_rig.c - the real firmware against the plant, through the real
 * protocol: homing lands on the switch edge, 1000 random legal moves leave
 * plant and firmware equal to the step, an over-fast axis stalls and the
 * drift is exactly the lost steps (and what the firmware then sees), the
 * VCD trace is well-formed and agrees with the plant, and a measurement
 * pass runs in virtual time. */
#include <math.h>
#include <time.h>
#include <unistd.h>

#include "plant.h"
#include "rigtest.h"

static int32_t lim(int32_t v, int32_t lo, int32_t hi)
{
	return v < lo ? lo : v > hi ? hi : v;
}

static void check_equal_positions(struct rigtest *t, const int32_t *fw)
{
	for (int a = 0; a < OGM_NAXES; a++)
		CHECK_EQ(plant_pos(simrig_get_plant(t->rig), a), fw[a]);
}

static void test_home(void)
{
	struct rigtest t;
	rigtest_up(&t, NULL, 1);
	struct ogm_msg_status st = rigtest_status(&t);
	CHECK_EQ(st.state, OGM_STATE_IDLE);
	CHECK_EQ(st.homed, 0x1f);
	/* each axis ends one back-off past its switch edge */
	for (int a = 0; a < OGM_NAXES; a++) {
		struct ogm_msg_config_axis c;
		simrig_axis_config(a, &c);
		CHECK_EQ(st.pos[a], c.home_offset + (int32_t)c.home_backoff);
	}
	check_equal_positions(&t, st.pos);
	rigtest_down(&t);
}

/* 1000 random legal moves (random axis subsets, random distances up to
 * 10 degrees, inside the soft limits): after every one the plant's
 * positions equal the firmware's move_done to the step, nothing stalled,
 * no direction-setup violation. */
static void test_moves(void)
{
	struct rigtest t;
	unsigned long long seed = 0x0123456789abcdefull;
	int32_t pos[OGM_NAXES];
	rigtest_up(&t, NULL, 1);
	struct ogm_msg_status st = rigtest_status(&t);
	memcpy(pos, st.pos, sizeof(pos));
	int moves = 0;
	for (int i = 0; i < 1000; i++) {
		uint8_t mask = (uint8_t)(check_rand(&seed) % 31 + 1);
		for (int a = 0; a < OGM_NAXES; a++) {
			if (!(mask & (1u << a)))
				continue;
			struct ogm_msg_config_axis c;
			simrig_axis_config(a, &c);
			int32_t span =
			        (int32_t)c.steps_per_rev / 36; /* 10 deg */
			int32_t d = (int32_t)(check_rand(&seed) %
			                      (uint64_t)(2 * span + 1)) -
			            span;
			pos[a] = lim(pos[a] + d, c.min_pos, c.max_pos);
		}
		struct ogm_msg_move_done done = {0};
		int e = rigtest_move(&t, mask, pos, &done);
		CHECK_EQ(e, OGM_OK);
		if (e)
			break;
		for (int a = 0; a < OGM_NAXES; a++)
			CHECK_EQ(done.pos[a], pos[a]);
		check_equal_positions(&t, done.pos);
		moves++;
	}
	CHECK_EQ(moves, 1000);
	st = rigtest_status(&t);
	check_equal_positions(&t, st.pos);
	for (int a = 0; a < OGM_NAXES; a++) {
		struct plant_axis_stats ps;
		plant_axis_stats(simrig_get_plant(t.rig), a, &ps);
		CHECK_EQ(ps.stalls, 0);
		CHECK_EQ(ps.lost, 0);
		CHECK_EQ(ps.setup_violations, 0);
		CHECK(ps.step_edges > 1000);
	}
	printf("1000 moves: %.1f s rig time\n",
	       (double)simrig_now_us(t.rig) / 1e6);
	rigtest_down(&t);
}

/* Light azimuth configured at 8000 steps/s, beyond the motor's 6000
 * steps/s pull-out rate: the motor stalls on the way out. The firmware is
 * open loop and cannot see it during the move (move_done reports the
 * commanded target); the drift is exactly the plant's lost steps. Moving
 * back to 0 then drives the real axis onto its home switch early, which
 * the firmware does see: it shuts down with "unexpected limit switch". */
static void test_stall(void)
{
	struct rigtest t;
	rigtest_up(&t, NULL, 0);
	struct ogm_msg m = {.id = OGM_MSG_ID_config_axis}, ev;
	simrig_axis_config(OGM_AXIS_LIGHT_AZ, &m.u.config_axis);
	m.u.config_axis.max_speed = 8000;
	CHECK_EQ(simhost_command(t.host, &m, S_US, NULL), OGM_OK);
	m.id = OGM_MSG_ID_home;
	m.u.home.mask = 0x1f;
	CHECK_EQ(simhost_command(t.host, &m, S_US, NULL), OGM_OK);
	CHECK_EQ(simhost_wait_id(t.host, OGM_MSG_ID_homed, 120 * S_US, &ev),
	         OGM_OK);
	struct ogm_msg_status st = rigtest_status(&t);
	int32_t pos[OGM_NAXES];
	memcpy(pos, st.pos, sizeof(pos));
	pos[OGM_AXIS_LIGHT_AZ] = 12000;
	struct ogm_msg_move_done done = {0};
	CHECK_EQ(rigtest_move(&t, 1u << OGM_AXIS_LIGHT_AZ, pos, &done), OGM_OK);
	CHECK_EQ(done.pos[OGM_AXIS_LIGHT_AZ], 12000);
	struct plant_axis_stats ps;
	struct plant *pl = simrig_get_plant(t.rig);
	plant_axis_stats(pl, OGM_AXIS_LIGHT_AZ, &ps);
	CHECK(ps.stalls >= 1);
	CHECK(ps.lost > 1000);
	int32_t real = plant_pos(pl, OGM_AXIS_LIGHT_AZ);
	CHECK_EQ(12000 - real, ps.lost); /* the drift, exactly */
	printf("stall: firmware 12000, plant %d, lost %lld steps\n", real,
	       (long long)ps.lost);
	int64_t lost = ps.lost;
	/* Back towards 0 in hops of 2000 steps, which peak at 4000 steps/s
	 * and so do not stall: the real axis reaches its switch edge (-89)
	 * while the firmware still counts lost - 89 steps. */
	int e = OGM_OK;
	while (pos[OGM_AXIS_LIGHT_AZ] > 0 && e == OGM_OK) {
		pos[OGM_AXIS_LIGHT_AZ] -= 2000;
		if (pos[OGM_AXIS_LIGHT_AZ] < 0)
			pos[OGM_AXIS_LIGHT_AZ] = 0;
		m.id = OGM_MSG_ID_move;
		m.u.move.mask = 1u << OGM_AXIS_LIGHT_AZ;
		memcpy(m.u.move.pos, pos, sizeof(pos));
		CHECK_EQ(simhost_command(t.host, &m, S_US, NULL), OGM_OK);
		e = simhost_wait(t.host, NULL, NULL, 20 * S_US, &ev);
		if (ev.id == OGM_MSG_ID_limit_hit)
			break;
		CHECK_EQ(ev.id, OGM_MSG_ID_move_done);
	}
	/* the firmware reports the switch, then shuts down */
	CHECK_EQ(ev.id, OGM_MSG_ID_limit_hit);
	CHECK_EQ(ev.u.limit_hit.axis, OGM_AXIS_LIGHT_AZ);
	CHECK_EQ(ev.u.limit_hit.pos[OGM_AXIS_LIGHT_AZ], -89 + lost);
	CHECK_EQ(simhost_wait_id(t.host, OGM_MSG_ID_fault, S_US, &ev), OGM_OK);
	CHECK_EQ(ev.u.fault.reason, OGM_FAULT_LIMIT);
	CHECK_EQ(ev.u.fault.axis, OGM_AXIS_LIGHT_AZ);
	CHECK_EQ(plant_pos(pl, OGM_AXIS_LIGHT_AZ), -89);
	plant_axis_stats(pl, OGM_AXIS_LIGHT_AZ, &ps);
	CHECK_EQ(ps.lost, lost); /* no more lost on the way back */
	st = rigtest_status(&t);
	CHECK_EQ(st.state, OGM_STATE_FAULT);
	CHECK_EQ(st.fault, OGM_FAULT_LIMIT);
	CHECK_EQ(st.pos[OGM_AXIS_LIGHT_AZ], -89 + lost);
	rigtest_down(&t);
}

/* The "stall AXIS for T" fault during a move: the motor is blocked for
 * 200 ms, every step the controller issues meanwhile is lost, and nothing
 * else. The firmware, open loop, reports the target; the plant's
 * position plus its lost steps is exactly that target, and the lost steps
 * are exactly the step edges seen during the window. */
static void test_stall_fault(void)
{
	struct rigtest t;
	char err[200];
	rigtest_up(&t, NULL, 1);
	struct plant *pl = simrig_get_plant(t.rig);
	struct ogm_msg_status st = rigtest_status(&t);
	int32_t pos[OGM_NAXES];
	memcpy(pos, st.pos, sizeof(pos));
	pos[OGM_AXIS_LIGHT_AZ] = 12000;
	uint64_t t0 = simrig_now_us(t.rig);
	CHECK_EQ(simrig_fault(t.rig, "at +1s stall light_az for 200ms", err,
	                      sizeof(err)),
	         OGM_OK);
	struct ogm_msg m = {.id = OGM_MSG_ID_move}, ev;
	m.u.move.mask = 1u << OGM_AXIS_LIGHT_AZ;
	memcpy(m.u.move.pos, pos, sizeof(pos));
	CHECK_EQ(simhost_command(t.host, &m, S_US, NULL), OGM_OK);
	struct plant_axis_stats a, b;
	simhost_run_until(t.host, t0 + S_US);
	plant_axis_stats(pl, OGM_AXIS_LIGHT_AZ, &a);
	simhost_run_until(t.host, t0 + S_US + 200000);
	plant_axis_stats(pl, OGM_AXIS_LIGHT_AZ, &b);
	CHECK_EQ(simhost_wait_id(t.host, OGM_MSG_ID_move_done, 20 * S_US, &ev),
	         OGM_OK);
	CHECK_EQ(ev.u.move_done.pos[OGM_AXIS_LIGHT_AZ], 12000);
	struct plant_axis_stats c;
	plant_axis_stats(pl, OGM_AXIS_LIGHT_AZ, &c);
	CHECK_EQ(a.lost, 0);
	CHECK(b.step_edges - a.step_edges > 500); /* it was moving fast */
	CHECK_EQ(c.lost, (int64_t)(b.step_edges - a.step_edges));
	CHECK_EQ(plant_pos(pl, OGM_AXIS_LIGHT_AZ) + c.lost, 12000);
	CHECK_EQ(c.stalls, 0); /* blocked, not a lost-sync stall */
	printf("stall fault: %lld steps lost in 200 ms\n", (long long)c.lost);
	rigtest_down(&t);
}

/* The trace of a homing run: header, declarations, monotonic times, only
 * declared ids, and as many step0 rising edges as the plant counted. */
static void test_vcd(void)
{
	struct rigtest t;
	struct simrig_opts o;
	char path[] = "/tmp/ogm-test-vcd-XXXXXX";
	int fd = mkstemp(path);
	CHECK(fd >= 0);
	close(fd);
	simrig_opts_default(&o);
	o.cam.max_width = o.cam.max_height = 16;
	o.vcd = path;
	rigtest_up(&t, &o, 1);
	struct plant_axis_stats ps;
	plant_axis_stats(simrig_get_plant(t.rig), 0, &ps);
	CHECK_EQ(simrig_close_trace(t.rig), OGM_OK);
	rigtest_down(&t);

	FILE *f = fopen(path, "r");
	CHECK(f != NULL);
	if (!f)
		return;
	char line[256], ids[128] = {0}, step0 = 0;
	int defs_done = 0, dump = 0, nvars = 0, header_ok = 0;
	long long last_t = -1, rises = 0, lines = 0, bad = 0;
	int level[128] = {0};
	while (fgets(line, sizeof(line), f)) {
		char code, name[64];
		lines++;
		if (!defs_done) {
			if (!strncmp(line, "$timescale 1us $end", 19))
				header_ok = 1;
			if (sscanf(line, "$var wire 1 %c %63s $end", &code,
			           name) == 2) {
				ids[(unsigned char)code] = 1;
				nvars++;
				if (!strcmp(name, "step0"))
					step0 = code;
			}
			if (!strncmp(line, "$enddefinitions", 15))
				defs_done = 1;
			continue;
		}
		if (line[0] == '#') {
			long long tt = atoll(line + 1);
			if (tt <= last_t)
				bad++;
			last_t = tt;
		} else if (!strncmp(line, "$dumpvars", 9)) {
			dump = 1;
		} else if (!strncmp(line, "$end", 4)) {
			dump = 0;
		} else if ((line[0] == '0' || line[0] == '1') &&
		           line[2] == '\n') {
			unsigned char c = (unsigned char)line[1];
			if (!ids[c])
				bad++;
			int v = line[0] - '0';
			if (!dump && v == level[c])
				bad++; /* a change must change */
			if (!dump && c == (unsigned char)step0 && v)
				rises++;
			level[c] = v;
		} else {
			bad++;
		}
	}
	fclose(f);
	unlink(path);
	CHECK(header_ok);
	CHECK(defs_done);
	CHECK_EQ(nvars, BOARD_PIN_COUNT);
	CHECK(step0 != 0);
	CHECK_EQ(bad, 0);
	CHECK_EQ(rises, (long long)ps.step_edges);
	CHECK(rises > 100);
	CHECK(lines > 1000);
}

/* A measurement pass in virtual time: for each light direction (theta 0..85
 * step 5 x phi 0..350 step 10 = 648; "pass N" does the first N), move,
 * then for each of the paper's 6 exposures arm the camera, trigger, and
 * take the FRAME. Prints rig time and wall time. */
static void test_pass(int ndir, int size)
{
	static const uint32_t exposures[6] = {2500,   20000,   125000,
	                                      800000, 5000000, 15000000};
	struct rigtest t;
	struct simrig_opts o;
	struct timespec w0, w1;
	simrig_opts_default(&o);
	o.cam.max_width = o.cam.max_height = size;
	o.cam.readout_us = 20000;
	clock_gettime(CLOCK_MONOTONIC, &w0);
	rigtest_up(&t, &o, 1);
	struct ogm_msg m = {.id = OGM_MSG_ID_set_shutter};
	m.u.set_shutter.open = 1;
	CHECK_EQ(simhost_command(t.host, &m, S_US, NULL), OGM_OK);
	simhost_run_until(t.host, simrig_now_us(t.rig) + 100000);
	struct ogm_msg_status st = rigtest_status(&t);
	int32_t pos[OGM_NAXES];
	memcpy(pos, st.pos, sizeof(pos));
	pos[OGM_AXIS_CAMERA] = 667; /* 15 degrees */
	int frames = 0, k = 0;
	uint32_t token = 0;
	for (int ti = 0; ti < 18 && k < ndir; ti++)
		for (int pi = 0; pi < 36 && k < ndir; pi++, k++) {
			int p = ti % 2 ? 35 - pi : pi; /* serpentine */
			pos[OGM_AXIS_LIGHT_EL] =
			        (int32_t)lround(ti * 5 * 16000 / 360.0);
			pos[OGM_AXIS_LIGHT_AZ] =
			        (int32_t)lround(p * 10 * 16000 / 360.0);
			if (rigtest_move(&t, 0x0d, pos, NULL)) {
				CHECK(0);
				goto out;
			}
			for (int e = 0; e < 6; e++) {
				uint8_t req[64];
				struct sim_endpoint_arm a = {
				        ++token, exposures[e],
				        SIM_ENDPOINT_TRIG_PULSE, 0, 0};
				uint8_t ans[64];
				CHECK_EQ(simhost_endpoint(
				                 t.host, req,
				                 sim_endpoint_enc_arm(req, &a),
				                 ans, sizeof(ans)),
				         SIM_ENDPOINT_OK);
				struct ogm_msg tr = {.id = OGM_MSG_ID_trigger};
				tr.u.trigger.token = token;
				tr.u.trigger.mode = OGM_TRIG_PULSE;
				tr.u.trigger.exposure_us = exposures[e];
				CHECK_EQ(simhost_command(t.host, &tr, 5 * S_US,
				                         NULL),
				         OGM_OK);
				struct sim_endpoint_frame f;
				CHECK_EQ(simhost_wait_frame(t.host, 30 * S_US,
				                            &f),
				         OGM_OK);
				CHECK_EQ(f.seq, token);
				CHECK_EQ(f.exposure_us, exposures[e]);
				CHECK_EQ(f.width, (uint32_t)size);
				frames++;
			}
		}
out:
	clock_gettime(CLOCK_MONOTONIC, &w1);
	CHECK_EQ(frames, 6 * ndir);
	double wall = (double)(w1.tv_sec - w0.tv_sec) +
	              (double)(w1.tv_nsec - w0.tv_nsec) / 1e9;
	printf("pass: %d directions x 6 exposures at %dx%d: %.1f s rig time "
	       "(%.2f h), %.2f s wall\n",
	       ndir, size, size, (double)simrig_now_us(t.rig) / 1e6,
	       (double)simrig_now_us(t.rig) / 3.6e9, wall);
	rigtest_down(&t);
}

int main(int argc, char **argv)
{
	const char *w = argc > 1 ? argv[1] : "";
	if (!*w || !strcmp(w, "home"))
		test_home();
	if (!*w || !strcmp(w, "moves"))
		test_moves();
	if (!*w || !strcmp(w, "stall"))
		test_stall();
	if (!*w || !strcmp(w, "stall_fault"))
		test_stall_fault();
	if (!*w || !strcmp(w, "vcd"))
		test_vcd();
	if (!strcmp(w, "pass"))
		test_pass(argc > 2 ? atoi(argv[2]) : 648,
		          argc > 3 ? atoi(argv[3]) : 64);
	return check_report();
}
