/* test_endpoint.c - `ogm-sim serve` over its real sockets: the endpoint
 * messages, the clock protocol (virtual time moves only during a WAIT; a
 * WAIT ends early when the controller wrote bytes, and those bytes are on
 * the link socket before the NOW; a FRAME comes before its NOW), errors,
 * link drop and reconnect, endpoint reconnect, realtime mode. The server
 * runs in a forked child (the sim port is one per process). */
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "../protocol/check.h"
#include "ogm_err.h"
#include "ogm_link.h"
#include "ogm_msg.h"
#include "serve.h"
#include "common/sim_endpoint.h"

static char dir[64], link_path[96], ep_path[96];
static pid_t child;

struct cli {
	int ep, link;
	struct ogm_link_host lh;
	struct ogm_msg ev[64];
	int nev;
	uint64_t now;
	uint8_t *msg; /* last message read */
	size_t cap;
};

static void start(int realtime)
{
	snprintf(dir, sizeof(dir), "/tmp/ogm-test-ep-XXXXXX");
	if (!mkdtemp(dir))
		exit(1);
	snprintf(link_path, sizeof(link_path), "%s/link", dir);
	snprintf(ep_path, sizeof(ep_path), "%s/ep", dir);
	child = fork();
	if (child == 0) {
		struct serve_opts o;
		prctl(PR_SET_PDEATHSIG, SIGTERM); /* never outlive the test */
		memset(&o, 0, sizeof(o));
		simrig_opts_default(&o.rig);
		o.rig.cam.max_width = o.rig.cam.max_height = 64;
		o.rig.realtime = realtime;
		o.link_path = link_path;
		o.socket_path = ep_path;
		_exit(serve_run(&o));
	}
}

static void stop(void)
{
	int st = 0;
	kill(child, SIGTERM);
	waitpid(child, &st, 0);
	CHECK(WIFEXITED(st) && WEXITSTATUS(st) == 0);
	rmdir(dir);
}

static int dial(const char *path)
{
	struct sockaddr_un a = {.sun_family = AF_UNIX};
	snprintf(a.sun_path, sizeof(a.sun_path), "%s", path);
	for (int i = 0; i < 500; i++) {
		int fd = socket(AF_UNIX, SOCK_STREAM, 0);
		if (fd >= 0 && !connect(fd, (struct sockaddr *)&a, sizeof(a)))
			return fd;
		if (fd >= 0)
			close(fd);
		usleep(10000);
	}
	return -1;
}

static void link_write(void *ctx, const uint8_t *buf, size_t len)
{
	struct cli *c = ctx;
	if (c->link >= 0 && write(c->link, buf, len) != (ssize_t)len)
		CHECK(0);
}

static void deliver(void *ctx, const uint8_t *p, size_t len)
{
	struct cli *c = ctx;
	struct ogm_msg m;
	if (ogm_msg_decode(&m, p, len) == OGM_OK && c->nev < 64)
		c->ev[c->nev++] = m;
}

static void readn(int fd, void *buf, size_t n)
{
	size_t got = 0;
	while (got < n) {
		ssize_t k = read(fd, (uint8_t *)buf + got, n - got);
		if (k <= 0) {
			fprintf(stderr, "endpoint read failed\n");
			exit(1);
		}
		got += (size_t)k;
	}
}

/* Read one endpoint message; returns its type, payload in c->msg. */
static uint32_t recv_msg(struct cli *c, uint32_t *len)
{
	uint8_t h[SIM_ENDPOINT_HEADER];
	readn(c->ep, h, sizeof(h));
	*len = sim_endpoint_get_u32(h + 4);
	if (*len > c->cap) {
		c->msg = realloc(c->msg, *len);
		c->cap = *len;
	}
	readn(c->ep, c->msg, *len);
	return sim_endpoint_get_u32(h);
}

static void send_raw(struct cli *c, const uint8_t *b, size_t n)
{
	CHECK_EQ(write(c->ep, b, n), (ssize_t)n);
}

/* Bytes now readable on the link without blocking (0: none). */
static size_t link_drain(struct cli *c)
{
	uint8_t buf[4096];
	size_t total = 0;
	for (;;) {
		ssize_t k = recv(c->link, buf, sizeof(buf), MSG_DONTWAIT);
		if (k <= 0)
			return total;
		total += (size_t)k;
		ogm_link_host_rx(&c->lh, buf, (size_t)k, c->now, deliver, c);
	}
}

/* WAIT until `until`; returns NOW's flags, *frames counts FRAMEs before
 * it, *link_bytes what the link had ready the moment NOW was read. */
static uint32_t wait_until(struct cli *c, uint64_t until, int *frames,
                           size_t *link_bytes)
{
	uint8_t b[32];
	uint32_t len, type;
	send_raw(c, b, sim_endpoint_enc_wait(b, until));
	if (frames)
		*frames = 0;
	while ((type = recv_msg(c, &len)) == SIM_ENDPOINT_FRAME)
		if (frames)
			(*frames)++;
	CHECK_EQ(type, SIM_ENDPOINT_NOW);
	struct sim_endpoint_now n = {0};
	CHECK_EQ(sim_endpoint_dec_now(&n, c->msg, len), OGM_OK);
	CHECK(n.now_us >= c->now);
	c->now = n.now_us;
	size_t lb = link_drain(c);
	if (link_bytes)
		*link_bytes = lb;
	ogm_link_host_poll(&c->lh, c->now);
	return n.flags;
}

/* Wait (rig time) for an event of id; 1 if it came. */
static int wait_event(struct cli *c, int id, uint64_t timeout,
                      struct ogm_msg *out)
{
	uint64_t limit = c->now + timeout;
	for (;;) {
		for (int i = 0; i < c->nev; i++)
			if (c->ev[i].id == id) {
				if (out)
					*out = c->ev[i];
				memmove(c->ev, c->ev + i + 1,
				        (size_t)(c->nev - i - 1) *
				                sizeof(c->ev[0]));
				c->nev--;
				return 1;
			}
		if (c->now >= limit)
			return 0;
		uint64_t t = limit, d = ogm_link_host_deadline(&c->lh);
		if (d && d < t)
			t = d;
		wait_until(c, t, NULL, NULL);
	}
}

static int command(struct cli *c, struct ogm_msg *m)
{
	uint8_t buf[OGM_MSG_MAX];
	int n = ogm_msg_encode(m, buf, sizeof(buf));
	CHECK(n > 0);
	CHECK_EQ(ogm_link_host_send(&c->lh, buf, (size_t)n, c->now), OGM_OK);
	struct ogm_msg r;
	for (;;) {
		if (!wait_event(c, OGM_MSG_ID_result, 2000000, &r))
			return OGM_ERR_TIMEOUT;
		if (r.u.result.cmd == m->id)
			return r.u.result.err;
	}
}

static uint32_t request(struct cli *c, const uint8_t *b, size_t n,
                        uint32_t *len)
{
	send_raw(c, b, n);
	return recv_msg(c, len);
}

static void cli_open(struct cli *c)
{
	memset(c, 0, sizeof(*c));
	c->ep = dial(ep_path);
	c->link = dial(link_path);
	CHECK(c->ep >= 0 && c->link >= 0);
	ogm_link_host_init(&c->lh, link_write, c);
}

static void cli_close(struct cli *c)
{
	close(c->ep);
	if (c->link >= 0)
		close(c->link);
	free(c->msg);
}

static void test_clock(void)
{
	struct cli c;
	uint8_t b[300];
	uint32_t len;
	start(0);
	cli_open(&c);
	/* HELLO */
	struct sim_endpoint_hello h = {SIM_ENDPOINT_VERSION, 0, "test"}, hr;
	CHECK_EQ(request(&c, b, sim_endpoint_enc_hello(b, &h), &len),
	         SIM_ENDPOINT_HELLO);
	CHECK_EQ(sim_endpoint_dec_hello(&hr, c.msg, len), OGM_OK);
	CHECK_EQ(hr.version, SIM_ENDPOINT_VERSION);
	CHECK_EQ(hr.flags, 0);
	CHECK(!strncmp(hr.name, "ogm-sim", 7));
	h.version = 99;
	CHECK_EQ(request(&c, b, sim_endpoint_enc_hello(b, &h), &len),
	         SIM_ENDPOINT_ERROR);
	struct sim_endpoint_error er = {0};
	CHECK_EQ(sim_endpoint_dec_error(&er, c.msg, len), OGM_OK);
	CHECK_EQ(er.err, OGM_ERR_VERSION);

	/* time stands still without a WAIT, even while wall time passes */
	struct sim_endpoint_plant p0, p1;
	CHECK_EQ(request(&c, b,
	                 sim_endpoint_enc_empty(b, SIM_ENDPOINT_PLANT_GET),
	                 &len),
	         SIM_ENDPOINT_PLANT);
	CHECK_EQ(sim_endpoint_dec_plant(&p0, c.msg, len), OGM_OK);
	usleep(100000);
	request(&c, b, sim_endpoint_enc_empty(b, SIM_ENDPOINT_PLANT_GET), &len);
	CHECK_EQ(sim_endpoint_dec_plant(&p1, c.msg, len), OGM_OK);
	CHECK_EQ(p0.now_us, 0);
	CHECK_EQ(p1.now_us, 0);

	/* a quiet WAIT ends exactly at its time */
	size_t lb;
	uint32_t fl = wait_until(&c, 1000000, NULL, &lb);
	CHECK_EQ(c.now, 1000000);
	CHECK_EQ(fl, SIM_ENDPOINT_NOW_TIME);
	CHECK_EQ(lb, 0);
	fl = wait_until(&c, 500000, NULL, NULL); /* the past: at once */
	CHECK_EQ(c.now, 1000000);

	/* identify on the link, then WAIT 10 s: the NOW comes at once
	 * (the reply is ready at this instant), and the reply is already
	 * readable on the link socket when the NOW arrives */
	struct ogm_msg m = {.id = OGM_MSG_ID_identify};
	m.u.identify.proto_version = OGM_PROTO_VERSION;
	uint8_t mb[OGM_MSG_MAX];
	int n = ogm_msg_encode(&m, mb, sizeof(mb));
	CHECK_EQ(ogm_link_host_send(&c.lh, mb, (size_t)n, c.now), OGM_OK);
	fl = wait_until(&c, c.now + 10000000, NULL, &lb);
	CHECK(fl & SIM_ENDPOINT_NOW_LINK);
	CHECK(!(fl & SIM_ENDPOINT_NOW_TIME));
	CHECK_EQ(c.now, 1000000);
	CHECK(lb > 0);
	CHECK(c.nev >= 1);
	CHECK_EQ(c.ev[0].id, OGM_MSG_ID_identify_reply);
	CHECK_EQ(c.ev[0].u.identify_reply.dict_hash, ogm_msg_dict_hash());

	/* errors */
	sim_endpoint_put_header(b, 0x7777, 0);
	CHECK_EQ(request(&c, b, SIM_ENDPOINT_HEADER, &len), SIM_ENDPOINT_ERROR);
	sim_endpoint_dec_error(&er, c.msg, len);
	CHECK_EQ(er.err, OGM_ERR_UNKNOWN_MSG);
	CHECK_EQ(er.request, 0x7777);
	sim_endpoint_put_header(b, SIM_ENDPOINT_WAIT, 4);
	memset(b + 8, 0, 4);
	CHECK_EQ(request(&c, b, 12, &len), SIM_ENDPOINT_ERROR);
	sim_endpoint_dec_error(&er, c.msg, len);
	CHECK_EQ(er.err, OGM_ERR_FRAME);
	CHECK_EQ(request(&c, b,
	                 sim_endpoint_enc_text(b, SIM_ENDPOINT_FAULT,
	                                       "at +1s explode"),
	                 &len),
	         SIM_ENDPOINT_ERROR);
	sim_endpoint_dec_error(&er, c.msg, len);
	CHECK_EQ(er.err, OGM_ERR_PARSE);
	CHECK(strstr(er.text, "line 1: unknown action 'explode'") != NULL);
	CHECK_EQ(request(&c, b,
	                 sim_endpoint_enc_text(b, SIM_ENDPOINT_SET_SAMPLE,
	                                       "velvet"),
	                 &len),
	         SIM_ENDPOINT_ERROR);
	sim_endpoint_dec_error(&er, c.msg, len);
	CHECK_EQ(er.err, OGM_ERR_NOT_FOUND);
	CHECK_EQ(request(&c, b,
	                 sim_endpoint_enc_text(b, SIM_ENDPOINT_SET_SAMPLE,
	                                       "white"),
	                 &len),
	         SIM_ENDPOINT_OK);
	CHECK_EQ(sim_endpoint_get_u32(c.msg), SIM_ENDPOINT_SET_SAMPLE);
	struct sim_endpoint_camera_info ci = {0};
	CHECK_EQ(
	        request(&c, b,
	                sim_endpoint_enc_empty(b, SIM_ENDPOINT_CAMERA_INFO_GET),
	                &len),
	        SIM_ENDPOINT_CAMERA_INFO);
	CHECK_EQ(sim_endpoint_dec_camera_info(&ci, c.msg, len), OGM_OK);
	CHECK_EQ(ci.bit_depth, 14);
	CHECK_EQ(ci.max_width, 64);
	CHECK(ci.gain_e_per_dn > 1.2f && ci.gain_e_per_dn < 1.3f);

	/* endpoint reconnect: the clock and the rig survive */
	close(c.ep);
	c.ep = dial(ep_path);
	CHECK(c.ep >= 0);
	request(&c, b, sim_endpoint_enc_empty(b, SIM_ENDPOINT_PLANT_GET), &len);
	CHECK_EQ(sim_endpoint_dec_plant(&p1, c.msg, len), OGM_OK);
	CHECK_EQ(p1.now_us, 1000000);

	/* WAIT at the limits of its u64: beyond the simulator's time limit
	 * it is refused (UINT64_MAX, the simulator's "never", once killed
	 * it with SIGFPE); at the limit itself the rig runs there and lives */
	const uint64_t limits[] = {UINT64_MAX, UINT64_MAX - 1,
	                           (uint64_t)1 << 63,
	                           SIM_ENDPOINT_TIME_MAX + 1};
	for (size_t i = 0; i < sizeof limits / sizeof *limits; i++) {
		CHECK_EQ(request(&c, b, sim_endpoint_enc_wait(b, limits[i]),
		                 &len),
		         SIM_ENDPOINT_ERROR);
		CHECK_EQ(sim_endpoint_dec_error(&er, c.msg, len), OGM_OK);
		CHECK_EQ(er.err, OGM_ERR_RANGE);
		CHECK_EQ(er.request, SIM_ENDPOINT_WAIT);
		CHECK(strstr(er.text, "beyond the simulator's time limit"));
	}
	fl = wait_until(&c, SIM_ENDPOINT_TIME_MAX, NULL, NULL);
	CHECK_EQ(c.now, SIM_ENDPOINT_TIME_MAX);
	CHECK(fl & SIM_ENDPOINT_NOW_TIME);
	request(&c, b, sim_endpoint_enc_empty(b, SIM_ENDPOINT_PLANT_GET), &len);
	CHECK_EQ(sim_endpoint_dec_plant(&p1, c.msg, len), OGM_OK);
	CHECK_EQ(p1.now_us, SIM_ENDPOINT_TIME_MAX);
	cli_close(&c);
	stop();
}

/* Homing, shutter, ARM + trigger: the FRAME arrives before its NOW, its
 * trigger times equal the controller's trigger_done, and a link drop
 * fault closes the link and refuses it until the drop ends. */
static void test_frame_and_drop(void)
{
	struct cli c;
	struct ogm_msg m, ev;
	uint8_t b[300];
	uint32_t len;
	start(0);
	cli_open(&c);
	for (int a = 0; a < OGM_NAXES; a++) {
		memset(&m, 0, sizeof(m));
		m.id = OGM_MSG_ID_config_axis;
		simrig_axis_config(a, &m.u.config_axis);
		CHECK_EQ(command(&c, &m), OGM_OK);
	}
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_config_safety;
	simrig_safety_config(&m.u.config_safety);
	m.u.config_safety.deadman_ms = 0; /* this client sends no heartbeat */
	CHECK_EQ(command(&c, &m), OGM_OK);
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_home;
	m.u.home.mask = 0x1f;
	CHECK_EQ(command(&c, &m), OGM_OK);
	CHECK(wait_event(&c, OGM_MSG_ID_homed, 60000000, &ev));
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_set_shutter;
	m.u.set_shutter.open = 1;
	CHECK_EQ(command(&c, &m), OGM_OK);
	wait_until(&c, c.now + 100000, NULL, NULL);

	struct sim_endpoint_arm arm = {7, 20000, SIM_ENDPOINT_TRIG_PULSE, 32,
	                               16};
	CHECK_EQ(request(&c, b, sim_endpoint_enc_arm(b, &arm), &len),
	         SIM_ENDPOINT_OK);
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_trigger;
	m.u.trigger.token = 7;
	m.u.trigger.mode = OGM_TRIG_PULSE;
	m.u.trigger.exposure_us = 20000;
	CHECK_EQ(command(&c, &m), OGM_OK);
	int frames = 0, got = 0;
	uint32_t fl = 0;
	uint64_t limit = c.now + 2000000;
	struct sim_endpoint_frame f = {0};
	while (!got && c.now < limit) {
		uint8_t wb[32];
		uint32_t type;
		send_raw(&c, wb, sim_endpoint_enc_wait(wb, limit));
		while ((type = recv_msg(&c, &len)) == SIM_ENDPOINT_FRAME) {
			CHECK_EQ(sim_endpoint_dec_frame(&f, c.msg, len),
			         OGM_OK);
			CHECK_EQ(f.seq, 7);
			CHECK_EQ(f.width, 32);
			CHECK_EQ(f.height, 16);
			CHECK_EQ(f.exposure_us, 20000);
			CHECK_EQ(f.bit_depth, 14);
			/* a lit white plate: well above the black level */
			CHECK(sim_endpoint_frame_px(&f, 3 * 8 * 32 + 1) > 1000);
			frames++;
			got = 1;
		}
		CHECK_EQ(type, SIM_ENDPOINT_NOW); /* FRAME came first */
		struct sim_endpoint_now nw = {0};
		sim_endpoint_dec_now(&nw, c.msg, len);
		c.now = nw.now_us;
		fl = nw.flags;
		link_drain(&c);
	}
	CHECK_EQ(frames, 1);
	CHECK(fl & SIM_ENDPOINT_NOW_FRAME);
	CHECK(wait_event(&c, OGM_MSG_ID_trigger_done, 1000000, &ev));
	CHECK_EQ(ev.u.trigger_done.token, 7);
	CHECK_EQ(ev.u.trigger_done.start_us, f.trig_start_us);
	CHECK_EQ(ev.u.trigger_done.end_us, f.trig_end_us);
	CHECK_EQ(f.trig_end_us - f.trig_start_us, 20000);

	/* link drop for 1 s: the sim closes the link; reconnects are
	 * refused (accepted and closed) until the drop ends */
	CHECK_EQ(request(&c, b,
	                 sim_endpoint_enc_text(b, SIM_ENDPOINT_FAULT,
	                                       "link drop for 1s"),
	                 &len),
	         SIM_ENDPOINT_OK);
	fl = wait_until(&c, c.now + 10000, NULL, NULL);
	uint8_t x;
	CHECK_EQ(recv(c.link, &x, 1, 0), 0); /* EOF: unplugged */
	close(c.link);
	c.link = dial(link_path);
	CHECK(c.link >= 0);
	wait_until(&c, c.now + 10000, NULL, NULL);
	CHECK_EQ(recv(c.link, &x, 1, 0), 0); /* refused */
	close(c.link);
	wait_until(&c, c.now + 1000000, NULL, NULL);
	c.link = dial(link_path);
	ogm_link_host_reset(&c.lh);
	memset(&m, 0, sizeof(m));
	m.id = OGM_MSG_ID_get_status;
	uint8_t mb[OGM_MSG_MAX];
	int n = ogm_msg_encode(&m, mb, sizeof(mb));
	CHECK_EQ(ogm_link_host_send(&c.lh, mb, (size_t)n, c.now), OGM_OK);
	CHECK(wait_event(&c, OGM_MSG_ID_status, 1000000, &ev));
	CHECK_EQ(ev.u.status.state, OGM_STATE_IDLE);
	cli_close(&c);
	stop();
}

/* --realtime: a WAIT of 200 ms of rig time takes about 200 ms of wall. */
static void test_realtime(void)
{
	struct cli c;
	uint8_t b[64];
	uint32_t len;
	struct timespec t0, t1;
	start(1);
	cli_open(&c);
	struct sim_endpoint_hello h = {SIM_ENDPOINT_VERSION, 0, "test"}, hr;
	request(&c, b, sim_endpoint_enc_hello(b, &h), &len);
	sim_endpoint_dec_hello(&hr, c.msg, len);
	CHECK_EQ(hr.flags, SIM_ENDPOINT_HELLO_REALTIME);
	wait_until(&c, 0, NULL, NULL);
	uint64_t start_us = c.now;
	clock_gettime(CLOCK_MONOTONIC, &t0);
	uint32_t fl = wait_until(&c, start_us + 200000, NULL, NULL);
	clock_gettime(CLOCK_MONOTONIC, &t1);
	double wall = (double)(t1.tv_sec - t0.tv_sec) * 1e3 +
	              (double)(t1.tv_nsec - t0.tv_nsec) / 1e6;
	CHECK(fl & SIM_ENDPOINT_NOW_TIME);
	CHECK(c.now >= start_us + 200000);
	CHECK(wall > 150 && wall < 1000);
	cli_close(&c);
	stop();
}

int main(int argc, char **argv)
{
	signal(SIGPIPE, SIG_IGN);
	const char *w = argc > 1 ? argv[1] : "";
	if (!*w || !strcmp(w, "clock"))
		test_clock();
	if (!*w || !strcmp(w, "frame"))
		test_frame_and_drop();
	if (!*w || !strcmp(w, "realtime"))
		test_realtime();
	return check_report();
}
