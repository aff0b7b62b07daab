/* test_ctrl.c - the controller handle against ogm-sim and a fake
 * controller: identify (mismatches refused with both versions named),
 * configuration, homing, moves and the firmware's refusals, shutter and
 * polarizer, clock sync, link drop and controller reset recovery.
 *
 *   test_ctrl OGM_SIM_BINARY
 */
#include <fcntl.h>
#include <math.h>
#include <termios.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include "link/clock.h"
#include "link/ctrl.h"
#include "cli/demo.h"
#include "util/log.h"
#include "ogm_err.h"
#include "ogm_link.h"
#include "rig/rig.h"
#include "link/session.h"
#include "link/simlink.h"
#include "../check.h"

static char logbuf[16384];
static int saved_fd = -1;
static char logpath[] = "/tmp/test_ctrl_log_XXXXXX";

/* stderr into logpath while a step runs, then into logbuf. */
static void capture_log(void)
{
	fflush(stderr);
	saved_fd = dup(2);
	if (!freopen(logpath, "w", stderr))
		abort();
}

static void end_log(void)
{
	FILE *f;
	size_t n;

	fflush(stderr);
	dup2(saved_fd, 2);
	close(saved_fd);
	f = fopen(logpath, "r");
	n = fread(logbuf, 1, sizeof logbuf - 1, f);
	logbuf[n] = 0;
	fclose(f);
}

/* ---- a fake controller that answers identify with another dictionary */

struct fake {
	struct ogm_link_ctrl link;
	int fd;
	int proto, hash_delta;
	int seen_status; /* a get_status arrived */
};

static void fake_write(void *ctx, const uint8_t *b, size_t n)
{
	struct fake *f = ctx;
	if (write(f->fd, b, n) != (ssize_t)n)
		_exit(3);
}

static void fake_deliver(void *ctx, const uint8_t *p, size_t n)
{
	struct fake *f = ctx;
	struct ogm_msg m, r;
	uint8_t buf[OGM_MSG_MAX];
	int len;

	if (ogm_msg_decode(&m, p, n))
		return;
	memset(&r, 0, sizeof r);
	if (m.id == OGM_MSG_ID_identify) {
		r.id = OGM_MSG_ID_identify_reply;
		r.u.identify_reply.proto_version = (uint16_t)f->proto;
		r.u.identify_reply.dict_hash =
		        ogm_msg_dict_hash() + (uint32_t)f->hash_delta;
		r.u.identify_reply.naxes = 5;
		strcpy(r.u.identify_reply.fw_version, "fake-9.9");
		len = ogm_msg_encode(&r, buf, sizeof buf);
		ogm_link_ctrl_send(&f->link, buf, (size_t)len);
	}
	if (m.id == OGM_MSG_ID_get_status && f->seen_status++ == 0) {
		/* the first (ctrl_open's) gets a status; the second none */
		r.id = OGM_MSG_ID_status;
		r.u.status.state = OGM_STATE_HOMING_REQUIRED;
		len = ogm_msg_encode(&r, buf, sizeof buf);
		ogm_link_ctrl_send(&f->link, buf, (size_t)len);
		memset(&r, 0, sizeof r);
	}
	memset(&r, 0, sizeof r);
	r.id = OGM_MSG_ID_result;
	r.u.result.cmd = m.id;
	r.u.result.err = m.id == OGM_MSG_ID_identify &&
	                                 m.u.identify.proto_version != f->proto
	                         ? OGM_ERR_VERSION
	                         : OGM_OK;
	r.u.result.axis = 0xff;
	len = ogm_msg_encode(&r, buf, sizeof buf);
	ogm_link_ctrl_send(&f->link, buf, (size_t)len);
}

/* Serve one connection on path in a child; returns its pid. */
static pid_t fake_start(const char *path, int proto, int hash_delta)
{
	struct sockaddr_un sa = {.sun_family = AF_UNIX};
	int ls = socket(AF_UNIX, SOCK_STREAM, 0);
	pid_t pid;

	snprintf(sa.sun_path, sizeof sa.sun_path, "%s", path);
	unlink(path);
	if (bind(ls, (struct sockaddr *)&sa, sizeof sa) || listen(ls, 1))
		abort();
	pid = fork();
	if (pid == 0) {
		struct fake f = {.proto = proto, .hash_delta = hash_delta};
		uint8_t buf[256];
		ssize_t n;
		f.fd = accept(ls, NULL, NULL);
		ogm_link_ctrl_init(&f.link, fake_write, &f);
		while ((n = read(f.fd, buf, sizeof buf)) > 0)
			ogm_link_ctrl_rx(&f.link, buf, (size_t)n, fake_deliver,
			                 &f);
		_exit(0);
	}
	close(ls);
	return pid;
}

static void test_identify_mismatch(void)
{
	char path[] = "/tmp/test_ctrl_fake.sock", spec[64];
	struct rig r;
	struct clock *clk = clock_new_real();
	struct ctrl *c = NULL;
	char msg[512];
	pid_t pid;
	int err, st;

	rig_defaults(&r);
	snprintf(spec, sizeof spec, "sim:%s", path);
	/* Same protocol version, another dictionary. */
	pid = fake_start(path, OGM_PROTO_VERSION, 1);
	capture_log();
	err = ctrl_open(spec, &r, clk, &c, msg, sizeof msg);
	end_log();
	CHECK_EQ(err, OGM_ERR_VERSION);
	CHECK(c == NULL);
	{
		char want[128];
		snprintf(want, sizeof want, "dictionary %08x",
		         (unsigned)(ogm_msg_dict_hash() + 1));
		CHECK(strstr(msg, want) != NULL);
		snprintf(want, sizeof want, "dictionary %08x",
		         (unsigned)ogm_msg_dict_hash());
		CHECK(strstr(msg, want) != NULL);
		CHECK(strstr(msg, "fake-9.9") != NULL);
	}
	kill(pid, SIGTERM);
	waitpid(pid, &st, 0);
	/* Another protocol version: the controller refuses our identify. */
	pid = fake_start(path, OGM_PROTO_VERSION + 1, 0);
	capture_log();
	err = ctrl_open(spec, &r, clk, &c, msg, sizeof msg);
	end_log();
	CHECK_EQ(err, OGM_ERR_VERSION);
	{
		char want[64];
		snprintf(want, sizeof want, "protocol %d",
		         OGM_PROTO_VERSION + 1);
		CHECK(strstr(msg, want) != NULL);
		snprintf(want, sizeof want, "protocol %d", OGM_PROTO_VERSION);
		CHECK(strstr(msg, want) != NULL);
	}
	kill(pid, SIGTERM);
	waitpid(pid, &st, 0);
	unlink(path);
	/* Nobody there at all. */
	capture_log();
	err = ctrl_open("sim:/tmp/test_ctrl_nobody.sock", &r, clk, &c, msg,
	                sizeof msg);
	end_log();
	CHECK_EQ(err, OGM_ERR_NODEV);
	CHECK(strstr(msg, "no controller at sim:/tmp/test_ctrl_nobody.sock") !=
	      NULL);
	CHECK_EQ(ctrl_open("bogus:x", &r, clk, &c, msg, sizeof msg),
	         OGM_ERR_INVAL);
	CHECK(strstr(msg, "'bogus:x' is not a controller") != NULL);
	clock_free(clk);
}

/* The serial transport on a real tty: a pty whose master side is a fake
 * controller that speaks our dictionary. Then the master closes: an
 * unplug, seen as a disconnect. */
static void test_serial_pty(void)
{
	int master = posix_openpt(O_RDWR | O_NOCTTY);
	char spec[128];
	struct rig r;
	struct clock *clk = clock_new_real();
	struct ctrl *c = NULL;
	struct ogm_msg_status st;
	pid_t pid;
	int err, status;

	if (master < 0 || grantpt(master) || unlockpt(master)) {
		printf("no pty here: serial test skipped\n");
		clock_free(clk);
		return;
	}
	snprintf(spec, sizeof spec, "serial:%s", ptsname(master));
	pid = fork();
	if (pid == 0) {
		struct fake f = {.proto = OGM_PROTO_VERSION, .fd = master};
		uint8_t buf[256];
		ssize_t n;
		struct termios tio;
		/* Hold the slave open too: reading a master whose slave was
		 * never opened fails with EIO (a race with the host). */
		int keep = open(ptsname(master), O_RDWR | O_NOCTTY);
		(void)keep;
		tcgetattr(master, &tio);
		cfmakeraw(&tio);
		tcsetattr(master, TCSANOW, &tio);
		ogm_link_ctrl_init(&f.link, fake_write, &f);
		/* Serve until the host sends get_status, then hang up. */
		while ((n = read(master, buf, sizeof buf)) > 0) {
			ogm_link_ctrl_rx(&f.link, buf, (size_t)n, fake_deliver,
			                 &f);
			if (f.seen_status == 2) /* ctrl_open's, then ours */
				break;
		}
		usleep(100000);
		_exit(0);
	}
	rig_defaults(&r);
	capture_log();
	err = ctrl_open(spec, &r, clk, &c, NULL, 0);
	end_log();
	CHECK_EQ(err, OGM_OK);
	close(master); /* the child's copy is the controller's end */
	if (!err) {
		CHECK(!strcmp(ctrl_get_info(c)->fw_version, "fake-9.9"));
		CHECK(strstr(ctrl_describe(c), "serial /dev/pts/") != NULL);
		/* The fake answers get_status with a result only, then
		 * closes: the query fails, and the tty reports the hangup. */
		err = ctrl_status(c, &st);
		CHECK(err == OGM_ERR_DISCONNECTED || err == OGM_ERR_TIMEOUT);
		waitpid(pid, &status, 0);
		capture_log();
		err = ctrl_status(c, &st);
		end_log();
		CHECK_EQ(err, OGM_ERR_DISCONNECTED);
	} else {
		kill(pid, SIGTERM);
		waitpid(pid, &status, 0);
	}
	ctrl_free(c);
	clock_free(clk);
}

/* ---- against ogm-sim --------------------------------------------------- */

static int open_sim(struct demo_sim *d, struct session *s, const char *simbin,
                    double collision)
{
	struct session_opts o = {0};
	char spec[400];
	const char *extra[] = {"-W", "16", "-H", "16", NULL};
	int err = demo_sim_start(d, simbin, extra);

	if (err)
		return err;
	snprintf(spec, sizeof spec, "sim:%s", d->link);
	o.controller = spec;
	o.sim_endpoint = d->socket;
	err = session_open(s, &o, 0, NULL, 0);
	if (err)
		return err;
	s->rig.collision_deg = collision;
	return ctrl_open(spec, &s->rig, s->clk, &s->ctrl, NULL, 0);
}

/* Shutter, polarizer and clock sync on a homed simulated controller. */
static void sim_outputs(struct session *s)
{
	struct ogm_msg_status st;
	struct sim_endpoint_plant pl;

	/* Shutter: the sense input follows. */
	CHECK_EQ(ctrl_shutter(s->ctrl, 1), OGM_OK);
	CHECK_EQ(ctrl_status(s->ctrl, &st), OGM_OK);
	CHECK(st.inputs & OGM_IN_SHUTTER_OPEN);
	CHECK_EQ(ctrl_shutter(s->ctrl, 0), OGM_OK);
	CHECK_EQ(ctrl_status(s->ctrl, &st), OGM_OK);
	CHECK(!(st.inputs & OGM_IN_SHUTTER_OPEN));
	/* Polarizer to 90 deg. */
	CHECK_EQ(ctrl_polarizer(s->ctrl, 90000), OGM_OK);
	CHECK_EQ(simlink_plant(s->sim, &pl), OGM_OK);
	CHECK_EQ(pl.polarizer_mdeg, 90000);
	/* Clock sync: the controller clock runs with the virtual clock, so
	 * the offset is stable to the microsecond over a rig minute. */
	{
		int64_t o1, o2;
		uint64_t rtt;
		CHECK_EQ(ctrl_clock_sync(s->ctrl, &o1, &rtt), OGM_OK);
		CHECK_EQ(ctrl_idle(s->ctrl, clock_now_us(s->clk) + 60000000),
		         OGM_OK);
		CHECK_EQ(ctrl_clock_sync(s->ctrl, &o2, &rtt), OGM_OK);
		CHECK(llabs(o2 - o1) <= (long long)rtt + 2);
	}
	/* The heartbeat kept the dead-man (5 s) quiet for that minute. */
	CHECK_EQ(ctrl_status(s->ctrl, &st), OGM_OK);
	CHECK_EQ(st.state, OGM_STATE_IDLE);
}

/* A link drop and a controller reset, both survived by ctrl_reconnect. */
static void sim_faults(struct session *s)
{
	struct ogm_msg_status st;
	int err;

	/* Link drop: the next command fails, reconnect, still homed. */
	{
		char t[256];
		int reset = -1;
		CHECK_EQ(simlink_fault(s->sim, "link drop for 2s", t, sizeof t),
		         OGM_OK);
		err = ctrl_status(s->ctrl, &st);
		if (err == OGM_OK) /* the drop takes effect in rig time */
			err = clock_sleep_us(s->clk, 100000),
			err = ctrl_status(s->ctrl, &st);
		CHECK(err == OGM_ERR_DISCONNECTED || err == OGM_ERR_TIMEOUT);
		capture_log();
		err = ctrl_reconnect(s->ctrl, 10000000, &reset);
		end_log();
		CHECK_EQ(err, OGM_OK);
		CHECK_EQ(reset, 0);
		CHECK_EQ(ctrl_status(s->ctrl, &st), OGM_OK);
		CHECK_EQ(st.homed, 0x1f);
	}
	/* Controller reset (power loss): homing is lost, reconnect says so. */
	{
		char t[256];
		int reset = -1;
		CHECK_EQ(simlink_fault(s->sim, "reset", t, sizeof t), OGM_OK);
		capture_log();
		/* The socket stays open (as a serial line would): the link's
		 * BOOT flag tells the host, and the command in flight is not
		 * trusted. */
		err = ctrl_status(s->ctrl, &st);
		CHECK_EQ(err, OGM_ERR_DISCONNECTED);
		err = ctrl_reconnect(s->ctrl, 10000000, &reset);
		end_log();
		CHECK_EQ(err, OGM_OK);
		CHECK_EQ(reset, 1);
		CHECK(strstr(logbuf, "controller rebooted") != NULL);
		CHECK(strstr(logbuf, "back after a reboot") != NULL);
		CHECK_EQ(ctrl_status(s->ctrl, &st), OGM_OK);
		CHECK_EQ(st.homed, 0);
		CHECK_EQ(ctrl_home(s->ctrl, 0x1f), OGM_OK);
	}
}

/* `ogm stop`: the software e-stop latches the e-stop state with the
 * shutter closed; preparing for the next command clears it, since the
 * e-stop input is not pressed (before, the host refused as if it were). */
static void sim_estop(struct session *s)
{
	struct ogm_msg_status st;
	int reset = 0;

	CHECK_EQ(ctrl_shutter(s->ctrl, 1), OGM_OK);
	CHECK_EQ(ctrl_estop(s->ctrl), OGM_OK);
	CHECK_EQ(ctrl_status(s->ctrl, &st), OGM_OK);
	CHECK_EQ(st.state, OGM_STATE_ESTOP);
	CHECK_EQ(st.fault, OGM_FAULT_ESTOP_CMD);
	CHECK(!(st.inputs & OGM_IN_SHUTTER_CMD));
	CHECK_EQ(ctrl_shutter(s->ctrl, 1), OGM_ERR_ESTOP); /* refused */
	CHECK_EQ(ctrl_prepare(s->ctrl, &reset), OGM_OK);
	CHECK_EQ(ctrl_status(s->ctrl, &st), OGM_OK);
	CHECK_EQ(st.fault, 0);
	CHECK(st.state != OGM_STATE_FAULT);
}

static void test_sim(const char *simbin)
{
	struct demo_sim d;
	struct session s;
	struct ogm_msg_status st;
	struct ogm_msg_result res;
	struct sim_endpoint_plant pl;
	int32_t pos[OGM_NAXES] = {0};
	int err = open_sim(&d, &s, simbin, 0);

	CHECK_EQ(err, OGM_OK);
	if (err) {
		session_close(&s);
		demo_sim_stop(&d);
		return;
	}
	CHECK_EQ(ctrl_get_info(s.ctrl)->proto_version, OGM_PROTO_VERSION);
	CHECK_EQ(ctrl_get_info(s.ctrl)->dict_hash, ogm_msg_dict_hash());
	CHECK_EQ(ctrl_status(s.ctrl, &st), OGM_OK);
	CHECK_EQ(st.state, OGM_STATE_HOMING_REQUIRED);
	CHECK_EQ(st.homed, 0);
	/* Not homed: refused by the firmware. */
	pos[OGM_AXIS_LIGHT_EL] = 400;
	CHECK_EQ(ctrl_move(s.ctrl, 1u << OGM_AXIS_LIGHT_EL, pos, &res),
	         OGM_ERR_NOT_HOMED);
	/* Home everything; the plant's positions are where the firmware
	 * thinks they are. */
	CHECK_EQ(ctrl_home(s.ctrl, 0x1f), OGM_OK);
	CHECK_EQ(ctrl_status(s.ctrl, &st), OGM_OK);
	CHECK_EQ(st.homed, 0x1f);
	CHECK_EQ(st.state, OGM_STATE_IDLE);
	/* Camera to 15 deg and light to 40/180 deg, together. (Collision
	 * checking is off until they are apart: after homing both arms
	 * point at the zenith.) */
	pos[OGM_AXIS_CAMERA] = rig_deg_to_steps(&s.rig, OGM_AXIS_CAMERA, 15);
	pos[OGM_AXIS_LIGHT_EL] =
	        rig_deg_to_steps(&s.rig, OGM_AXIS_LIGHT_EL, 40);
	pos[OGM_AXIS_LIGHT_AZ] =
	        rig_deg_to_steps(&s.rig, OGM_AXIS_LIGHT_AZ, 180);
	CHECK_EQ(ctrl_move(s.ctrl, 0x0d, pos, &res), OGM_OK);
	struct ogm_msg_move_done md;
	CHECK_EQ(ctrl_wait_move(s.ctrl, &md), OGM_OK);
	CHECK_EQ(md.pos[OGM_AXIS_LIGHT_EL], pos[OGM_AXIS_LIGHT_EL]);
	CHECK_EQ(md.pos[OGM_AXIS_LIGHT_AZ], pos[OGM_AXIS_LIGHT_AZ]);
	CHECK_EQ(simlink_plant(s.sim, &pl), OGM_OK);
	for (int a = 0; a < OGM_NAXES; a++)
		if (0x0d & (1u << a))
			CHECK_EQ(pl.pos[a], pos[a]);
	/* Soft limit: refused, naming the axis and the limit. */
	int32_t bad[OGM_NAXES];
	memcpy(bad, pos, sizeof bad);
	bad[OGM_AXIS_LIGHT_EL] =
	        rig_deg_to_steps(&s.rig, OGM_AXIS_LIGHT_EL, 86);
	CHECK_EQ(ctrl_move(s.ctrl, 0x0d, bad, &res), OGM_ERR_SOFT_LIMIT);
	CHECK_EQ(res.axis, OGM_AXIS_LIGHT_EL);
	CHECK_EQ(res.detail, rig_deg_to_steps(&s.rig, OGM_AXIS_LIGHT_EL, 85));
	/* Collision, 5 deg from now on: the light onto the camera. */
	s.rig.collision_deg = 5;
	CHECK_EQ(ctrl_prepare(s.ctrl, NULL), OGM_OK);
	memcpy(bad, pos, sizeof bad);
	bad[OGM_AXIS_LIGHT_EL] =
	        rig_deg_to_steps(&s.rig, OGM_AXIS_LIGHT_EL, 15);
	bad[OGM_AXIS_LIGHT_AZ] = 0;
	CHECK_EQ(ctrl_move(s.ctrl, 0x0d, bad, &res), OGM_ERR_COLLISION);
	/* Nothing moved by the refusals. */
	{
		struct sim_endpoint_plant p2;
		CHECK_EQ(simlink_plant(s.sim, &p2), OGM_OK);
		for (int a = 0; a < OGM_NAXES; a++)
			CHECK_EQ(p2.step_edges[a], pl.step_edges[a]);
	}
	sim_outputs(&s);
	sim_faults(&s);
	sim_estop(&s);
	session_close(&s);
	demo_sim_stop(&d);
}

int main(int argc, char **argv)
{
	int fd = mkstemp(logpath);

	if (fd < 0 || argc < 2) {
		fprintf(stderr, "usage: test_ctrl OGM_SIM\n");
		return 2;
	}
	close(fd);
	signal(SIGPIPE, SIG_IGN);
	log_set_level(LOG_INFO);
	test_identify_mismatch();
	test_serial_pty();
	test_sim(argv[1]);
	unlink(logpath);
	return check_report();
}
