/* serve.c - sockets and the poll loop around simrig
 *
 * Virtual mode: a WAIT runs simrig synchronously (it is compute-bound and
 * fast), so a request cannot arrive "during" it; the NOW is queued only
 * after every controller byte produced so far has been written to the link
 * client (the endpoint's ordering rule). Realtime mode: rig time follows
 * CLOCK_MONOTONIC; the loop sleeps in poll() until the next rig event, and
 * a WAIT ends at its time, on output for the host, or on a new request.
 */
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "common/text.h" // ogm_text_fprintf
#include "ogm_err.h"
#include "serve.h"
#include "gvcam.h"      // the camera as a GigE Vision device
#include "usb_gadget.h" // the link as a real USB device
#include "ptpip.h"      // the PTP camera's transports
#include "ptpusb.h"
#include "uvcdev.h" // the camera as a UVC device over USB/IP
#include "rxbuf.h"  // the endpoint's input

static volatile sig_atomic_t stop_flag;

static void on_signal(int sig)
{
	(void)sig;
	stop_flag = 1;
}

struct server {
	const struct serve_opts *o;
	struct simrig *rig;
	int link_l, ep_l;       /* listening sockets */
	int link_c, ep_c;       /* clients, -1 none */
	int pty_m, pty_s;       /* pty master and our slave handle, -1 none */
	struct usb_gadget *usb; /* --usb-gadget, or NULL */
	struct ptpcam *ptp;     /* --ptpip, or NULL */
	int usb_fd;             /* its stream socket, -1 none */
	struct gvcam *gv;       /* --gige, or NULL */
	struct uvcdev *uvc;     /* --usbip, or NULL */
	unsigned epoch;         /* simrig link epoch seen */
	struct rxbuf in;        /* endpoint input (one message at most) */
	struct simrig_buf ep_out;
	int waiting;         /* a WAIT is pending */
	int link_unseen;     /* link bytes written while no WAIT was pending */
	uint64_t until_us;   /* its time */
	uint32_t wait_flags; /* gathered while it runs */
	uint64_t t0_ns;      /* realtime: wall clock at rig time 0 */
};

static uint64_t mono_ns(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (uint64_t)ts.tv_sec * 1000000000ull + (uint64_t)ts.tv_nsec;
}

static uint64_t wall_us(const struct server *s)
{
	return (mono_ns() - s->t0_ns) / 1000;
}

static int listen_unix(const char *path)
{
	struct sockaddr_un a;
	if (strlen(path) >= sizeof(a.sun_path)) {
		ogm_text_fprintf(stderr, "ogm-sim: socket path too long: %s\n",
		                 path);
		return -1;
	}
	int fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
	if (fd < 0)
		return -1;
	memset(&a, 0, sizeof(a));
	a.sun_family = AF_UNIX;
	strcpy(a.sun_path, path);
	unlink(path); /* a stale socket from an earlier run */
	if (bind(fd, (struct sockaddr *)&a, sizeof(a)) || listen(fd, 4)) {
		ogm_text_fprintf(stderr, "ogm-sim: %s: %s\n", path,
		                 strerror(errno));
		close(fd);
		return -1;
	}
	fcntl(fd, F_SETFL, O_NONBLOCK);
	return fd;
}

static int open_pty(struct server *s)
{
	s->pty_m = posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
	if (s->pty_m < 0 || grantpt(s->pty_m) || unlockpt(s->pty_m))
		return -1;
	const char *name = ptsname(s->pty_m);
	if (!name)
		return -1;
	/* Keep a slave handle open so the master never sees a hang-up when
	 * the user's program closes it, and make it raw (binary frames). */
	s->pty_s = open(name, O_RDWR | O_NOCTTY | O_CLOEXEC);
	if (s->pty_s < 0)
		return -1;
	struct termios t;
	if (tcgetattr(s->pty_s, &t) == 0) {
		cfmakeraw(&t);
		tcsetattr(s->pty_s, TCSANOW, &t);
	}
	fcntl(s->pty_m, F_SETFL, O_NONBLOCK);
	ogm_text_fprintf(stderr, "ogm-sim: link pty %s\n", name);
	return 0;
}

static void close_fd(int *fd)
{
	if (*fd >= 0)
		close(*fd);
	*fd = -1;
}

/* Write as much of b as the fd takes now. -1 when the peer is gone. */
static int flush(int fd, struct simrig_buf *b)
{
	while (b->len) {
		ssize_t k = write(fd, b->data, b->len);
		if (k < 0 && errno == EINTR)
			continue;
		if (k < 0 && (errno == EAGAIN || errno == EWOULDBLOCK))
			return 0;
		if (k <= 0)
			return -1;
		simrig_buf_consume(b, (size_t)k);
	}
	return 0;
}

/* Controller bytes go to the link client (and the pty). With nobody
 * connected they are lost, as on an unplugged cable. */
static void flush_link(struct server *s)
{
	struct simrig_buf *b = simrig_link_out(s->rig);
	if (!b->len)
		return;
	if (s->pty_m >= 0) {
		/* the pty is best effort: a full pty drops bytes */
		ssize_t k = write(s->pty_m, b->data, b->len);
		(void)k;
	}
	if (s->usb_fd >= 0) {
		/* like a cable: what does not fit now is lost, the protocol's
		 * retransmission recovers */
		ssize_t k = send(s->usb_fd, b->data, b->len, MSG_DONTWAIT);
		(void)k;
	}
	if (s->link_c < 0) {
		b->len = 0;
		return;
	}
	size_t before = b->len;
	if (flush(s->link_c, b) < 0) {
		close_fd(&s->link_c);
		b->len = 0;
	} else if (b->len < before && !s->waiting) {
		s->link_unseen = 1; /* the next WAIT must not sleep past it */
	}
}

/* Read every byte the host already wrote to the link (WAIT rule). */
static void read_link(struct server *s, int fd)
{
	uint8_t buf[4096];
	for (;;) {
		ssize_t k = read(fd, buf, sizeof(buf));
		if (k > 0) {
			simrig_link_write(s->rig, buf, (size_t)k);
			continue;
		}
		if (k < 0 && errno == EINTR)
			continue;
		if (k < 0 && (errno == EAGAIN || errno == EWOULDBLOCK))
			return;
		if (fd == s->link_c) /* EOF or error: the host left */
			close_fd(&s->link_c);
		if (fd == s->usb_fd) {
			ogm_text_fprintf(stderr,
			                 "ogm-sim: USB gadget link closed\n");
			s->usb_fd = -1;
		}
		return;
	}
}

static void end_wait(struct server *s, uint32_t flags)
{
	struct simrig_buf *fr = simrig_frames_out(s->rig);
	simrig_buf_put(&s->ep_out, fr->data, fr->len);
	fr->len = 0;
	simrig_now(s->rig, s->wait_flags | flags, &s->ep_out);
	s->waiting = 0;
	s->wait_flags = 0;
	s->link_unseen = 0;
}

/* Drive a pending WAIT as far as possible without blocking. */
static void progress_wait(struct server *s)
{
	if (!s->waiting)
		return;
	if (s->wait_flags && !simrig_link_out(s->rig)->len) {
		end_wait(s, 0); /* news already (unseen link bytes) */
		return;
	}
	if (!s->o->rig.realtime) {
		s->wait_flags |= simrig_run(s->rig, s->until_us, 1);
	} else {
		uint64_t now = wall_us(s);
		/* simrig's TIME means "reached now", not the WAIT's time */
		s->wait_flags |=
		        simrig_run(s->rig,
		                   now < s->until_us ? now : s->until_us, 1) &
		        ~SIM_ENDPOINT_NOW_TIME;
		if (simrig_now_us(s->rig) >= s->until_us)
			s->wait_flags |= SIM_ENDPOINT_NOW_TIME;
	}
	/* the PTP camera's objects and events go out before the NOW */
	if (s->ptp)
		ptpcam_take_frames(s->ptp, simrig_frames_out(s->rig));
	flush_link(s);
	int out =
	        simrig_link_out(s->rig)->len || simrig_frames_out(s->rig)->len;
	uint32_t why = s->wait_flags &
	               (SIM_ENDPOINT_NOW_TIME | SIM_ENDPOINT_NOW_LINK |
	                SIM_ENDPOINT_NOW_FRAME | SIM_ENDPOINT_NOW_RESET |
	                SIM_ENDPOINT_NOW_LINK_DOWN);
	/* NOW only once the link bytes are out of our hands */
	if ((why || out) && !simrig_link_out(s->rig)->len)
		end_wait(s, 0);
}

/* Handle one complete endpoint message in s->in. */
static void dispatch(struct server *s, uint32_t type, const uint8_t *p,
                     size_t n)
{
	if (s->o->verbose > 1)
		ogm_text_fprintf(stderr, "ogm-sim: endpoint %s (%zu bytes)\n",
		                 sim_endpoint_type_name(type), n);
	if (s->waiting) /* a request ends the pending WAIT first */
		end_wait(s, SIM_ENDPOINT_NOW_REQUEST);
	if (type == SIM_ENDPOINT_WAIT) {
		uint64_t until;
		if (sim_endpoint_dec_wait(&until, p, n)) {
			simrig_request(s->rig, type, p, n, &s->ep_out);
			return;
		}
		if (s->link_c >= 0)
			read_link(s, s->link_c);
		if (s->pty_m >= 0)
			read_link(s, s->pty_m);
		if (s->usb_fd >= 0)
			read_link(s, s->usb_fd);
		s->waiting = 1;
		s->until_us = until;
		/* controller bytes the host got before this WAIT are news it
		 * may not have read yet: answer at once */
		s->wait_flags = s->link_unseen ? SIM_ENDPOINT_NOW_LINK : 0;
		progress_wait(s);
		return;
	}
	simrig_request(s->rig, type, p, n, &s->ep_out);
}

/* Parse what arrived on the endpoint socket. Returns -1 to drop the
 * client (it left, or sent a header we cannot skip). */
static int read_endpoint(struct server *s)
{
	for (;;) {
		if (s->waiting)
			return 0; /* one request at a time (virtual mode) */
		size_t need = SIM_ENDPOINT_HEADER;
		if (s->in.len >= SIM_ENDPOINT_HEADER) {
			uint32_t type = sim_endpoint_get_u32(s->in.data);
			uint32_t len = sim_endpoint_get_u32(s->in.data + 4);
			if (len > sim_endpoint_payload_max(type) ||
			    type == SIM_ENDPOINT_FRAME) {
				fprintf(stderr,
				        "ogm-sim: endpoint: bad header "
				        "(type 0x%x, len %u), closing\n",
				        type, len);
				return -1;
			}
			need += len;
			if (s->in.len >= need) {
				dispatch(s, type,
				         s->in.data + SIM_ENDPOINT_HEADER, len);
				memmove(s->in.data, s->in.data + need,
				        s->in.len - need);
				s->in.len -= need;
				continue;
			}
		}
		int r = rxbuf_fill(&s->in, s->ep_c, need);
		if (r <= 0)
			return r;
	}
}

static void accept_client(struct server *s, int l, int *c, const char *what)
{
	int fd = accept4(l, NULL, NULL, SOCK_NONBLOCK | SOCK_CLOEXEC);
	if (fd < 0)
		return;
	if (*c >= 0 || (l == s->link_l && simrig_link_down(s->rig))) {
		/* busy, or the cable is "unplugged": refuse */
		close(fd);
		return;
	}
	*c = fd;
	if (s->o->verbose)
		ogm_text_fprintf(stderr, "ogm-sim: %s client connected\n",
		                 what);
}

static void drop_endpoint(struct server *s)
{
	close_fd(&s->ep_c);
	s->in.len = 0;
	s->ep_out.len = 0;
	s->waiting = 0;
	/* frames for a client that left are lost with it */
	simrig_frames_out(s->rig)->len = 0;
	if (s->o->verbose)
		ogm_text_fprintf(stderr, "ogm-sim: endpoint client left\n");
}

static int poll_timeout_ms(struct server *s)
{
	if (!s->o->rig.realtime)
		return s->waiting ? 0 : -1;
	uint64_t next = simrig_next_event_us(s->rig);
	if (s->waiting && s->until_us < next)
		next = s->until_us;
	uint64_t now = wall_us(s);
	if (next <= now)
		return 0;
	uint64_t ms = (next - now + 999) / 1000;
	return ms > 100 ? 100 : (int)ms;
}

/* A software release with no host on the endpoint: nobody else moves the
 * rig's clock, so the camera's exposure runs it (virtual mode). */
static void run_ptp_alone(struct server *s)
{
	uint64_t until;

	if (!s->ptp)
		return;
	if (!s->o->rig.realtime && s->ep_c < 0 &&
	    ptpcam_exposing(s->ptp, &until))
		simrig_run(s->rig, until, 1);
	ptpcam_take_frames(s->ptp, simrig_frames_out(s->rig));
	flush_link(s);
}

/* The PTP camera and its cable: PTP/IP or USB over USB/IP. */
static int open_ptp(struct server *s, char *err, size_t len)
{
	const struct ptpcam_opts *o = &s->o->ptp;
	struct ptpcam_wire w;
	int e = ptpcam_new(s->rig, o, &s->ptp, err, len);

	if (!e)
		e = o->usb ? ptpusb_new(s->ptp, o->port, s->o->verbose, &w, err,
		                        len)
		           : ptpip_new(s->ptp, o->port, &w, err, len);
	if (e) {
		ptpcam_free(s->ptp);
		s->ptp = NULL;
		return e;
	}
	ptpcam_attach(s->ptp, &w);
	ogm_text_fprintf(stderr, "ogm-sim: %s camera on 127.0.0.1:%d%s\n",
	                 o->usb ? "PTP USB (USB/IP)" : "PTP/IP", o->port,
	                 o->usb ? " (busid 1-1)" : "");
	return OGM_OK;
}

static int loop(struct server *s)
{
	while (!stop_flag) {
		if (simrig_link_epoch(s->rig) != s->epoch) {
			s->epoch = simrig_link_epoch(s->rig);
			close_fd(&s->link_c); /* link drop fault */
		}
		if (s->o->rig.realtime && !s->waiting) {
			simrig_run(s->rig, wall_us(s), 0);
		}
		run_ptp_alone(s);
		progress_wait(s);
		flush_link(s);
		if (s->ep_c >= 0 && flush(s->ep_c, &s->ep_out) < 0)
			drop_endpoint(s);

		struct pollfd pf[7 + 2 + 8];
		int n = 0, ipt = -1, il = -1, ie = -1, ic = -1, iq = -1,
		    ip = -1, iu = -1, ig = -1;
		/* A second client waits in the listen backlog until the
		 * first has left (so a quick reconnect is never refused);
		 * during a link drop the link listener accepts and closes. */
		if (s->link_c < 0 || simrig_link_down(s->rig))
			pf[il = n++] = (struct pollfd){s->link_l, POLLIN, 0};
		if (s->ep_c < 0)
			pf[ie = n++] = (struct pollfd){s->ep_l, POLLIN, 0};
		if (s->link_c >= 0)
			pf[ic = n++] = (struct pollfd){
			        s->link_c,
			        (short)(POLLIN |
			                (simrig_link_out(s->rig)->len ? POLLOUT
			                                              : 0)),
			        0};
		if (s->ep_c >= 0)
			pf[iq = n++] = (struct pollfd){
			        s->ep_c,
			        (short)((s->waiting ? 0 : POLLIN) |
			                (s->ep_out.len ? POLLOUT : 0)),
			        0};
		if (s->pty_m >= 0)
			pf[ip = n++] = (struct pollfd){s->pty_m, POLLIN, 0};
		if (s->usb_fd >= 0)
			pf[iu = n++] = (struct pollfd){s->usb_fd, POLLIN, 0};
		if (s->gv)
			pf[ig = n++] =
			        (struct pollfd){gvcam_fd(s->gv), POLLIN, 0};
		int iuvc = n,
		    nuvc = s->uvc ? uvcdev_pollfds(s->uvc, pf + n, 2) : 0;
		n += nuvc;
		int nptp = -1;
		if (s->ptp) {
			ipt = n;
			nptp = ptpcam_pollfds(s->ptp, pf + n, 8);
			n += nptp;
		}
		int t = poll_timeout_ms(s);
		if (nptp == 0 && (t < 0 || t > 100))
			t = 100; /* the PTP camera is unplugged: look again */
		uint64_t ptp_until;
		if (s->ptp && !s->o->rig.realtime && s->ep_c < 0 &&
		    ptpcam_exposing(s->ptp, &ptp_until))
			t = 0; /* run_ptp_alone has work */
		if (s->waiting && simrig_link_out(s->rig)->len)
			t = -1; /* blocked on the host reading its link */
		if (s->uvc) {   /* the UVC camera's next frame is due */
			int tu = uvcdev_timeout_ms(s->uvc);
			if (tu >= 0 && (t < 0 || tu < t))
				t = tu;
		}
		int k = poll(pf, (nfds_t)n, t);
		if (k < 0 && errno != EINTR) {
			perror("ogm-sim: poll");
			return 1;
		}
		if (s->uvc) /* also when nothing arrived: a frame may be due */
			uvcdev_handle(s->uvc, pf + iuvc, k > 0 ? nuvc : 0);
		if (k <= 0)
			continue;
		if (ig >= 0 && pf[ig].revents & POLLIN)
			gvcam_serve(s->gv);
		if (ipt >= 0)
			ptpcam_handle(s->ptp, pf + ipt, n - ipt);
		if (il >= 0 && pf[il].revents & POLLIN)
			accept_client(s, s->link_l, &s->link_c, "link");
		if (ie >= 0 && pf[ie].revents & POLLIN)
			accept_client(s, s->ep_l, &s->ep_c, "endpoint");
		if (ic >= 0 && pf[ic].revents & (POLLIN | POLLHUP | POLLERR))
			read_link(s, pf[ic].fd);
		if (ip >= 0 && pf[ip].revents & POLLIN)
			read_link(s, s->pty_m);
		if (iu >= 0 && s->usb_fd >= 0 &&
		    pf[iu].revents & (POLLIN | POLLHUP | POLLERR))
			read_link(s, s->usb_fd);
		if (iq >= 0 && s->ep_c >= 0 &&
		    pf[iq].revents & (POLLIN | POLLHUP | POLLERR) &&
		    read_endpoint(s) < 0)
			drop_endpoint(s);
	}
	return 0;
}

int serve_run(const struct serve_opts *o)
{
	struct server s = {.o = o,
	                   .link_l = -1,
	                   .ep_l = -1,
	                   .link_c = -1,
	                   .ep_c = -1,
	                   .pty_m = -1,
	                   .pty_s = -1,
	                   .usb_fd = -1};
	char err[300];
	int rc = 1;
	if (!o->link_path || !o->socket_path) {
		ogm_text_fprintf(stderr,
		                 "ogm-sim serve: --link and --socket are "
		                 "required\n");
		return 2;
	}
	if (simrig_new(&o->rig, &s.rig, err, sizeof(err))) {
		ogm_text_fprintf(stderr, "ogm-sim: %s\n", err);
		return 1;
	}
	if (o->faults &&
	    simrig_fault_file(s.rig, o->faults, err, sizeof(err))) {
		ogm_text_fprintf(stderr, "ogm-sim: %s\n", err);
		simrig_free(s.rig);
		return 2;
	}
	struct sigaction sa;
	memset(&sa, 0, sizeof(sa));
	sa.sa_handler = on_signal;
	sigaction(SIGINT, &sa, NULL);
	sigaction(SIGTERM, &sa, NULL);
	signal(SIGPIPE, SIG_IGN);
	s.t0_ns = mono_ns();
	/* The camera first: who waits for the sockets (ogm demo) then finds
	 * it answering. */
	if (o->gige) {
		if (gvcam_new(s.rig, o->gige, "OGMSIM01", &s.gv, err,
		              sizeof err)) {
			ogm_text_fprintf(stderr, "ogm-sim: --gige %s: %s\n",
			                 o->gige, err);
			goto out;
		}
		fprintf(stderr,
		        "ogm-sim: GigE Vision camera on %s (ogm: genicam:%s)\n",
		        o->gige, o->gige);
	}
	if (o->usbip) {
		struct uvcdev_opts uo = o->uvc;
		uo.verbose = o->verbose;
		if (uvcdev_new(s.rig, &uo, &s.uvc, err, sizeof err)) {
			ogm_text_fprintf(stderr, "ogm-sim: --usbip: %s\n", err);
			goto out;
		}
		fprintf(stderr,
		        "ogm-sim: UVC camera over USB/IP on 127.0.0.1:%d "
		        "(busid 1-1)\n",
		        o->uvc.port);
	}
	s.link_l = listen_unix(o->link_path);
	s.ep_l = listen_unix(o->socket_path);
	if (s.link_l < 0 || s.ep_l < 0)
		goto out;
	if (o->ptpip && open_ptp(&s, err, sizeof(err))) {
		ogm_text_fprintf(stderr, "ogm-sim: %s\n", err);
		goto out;
	}
	if (o->pty && open_pty(&s)) {
		perror("ogm-sim: pty");
		goto out;
	}
	if (o->usb_udc) {
		if (usb_gadget_new(&s.usb, "ogm-sim", o->usb_udc, "SIM0001")) {
			fprintf(stderr,
			        "ogm-sim: USB gadget on %s failed (needs "
			        "root, configfs and usb_f_fs)\n",
			        o->usb_udc);
			goto out;
		}
		s.usb_fd = usb_gadget_fd(s.usb);
		/* read_link() drains until EAGAIN, like the link socket */
		if (fcntl(s.usb_fd, F_SETFL,
		          fcntl(s.usb_fd, F_GETFL) | O_NONBLOCK)) {
			perror("ogm-sim: usb");
			goto out;
		}
		ogm_text_fprintf(stderr,
		                 "ogm-sim: link also as USB device on %s\n",
		                 o->usb_udc);
	}
	if ((o->pty || o->usb_udc) && !o->rig.realtime)
		ogm_text_fprintf(stderr,
		                 "ogm-sim: note: without --realtime the rig's "
		                 "clock only moves on endpoint WAITs\n");
	ogm_text_fprintf(stderr, "ogm-sim: serving link %s, endpoint %s%s\n",
	                 o->link_path, o->socket_path,
	                 o->rig.realtime ? " (realtime)" : "");
	rc = loop(&s);
	if (simrig_close_trace(s.rig)) {
		ogm_text_fprintf(stderr,
		                 "ogm-sim: writing the VCD trace failed\n");
		rc = 1;
	}
	if (simrig_close_trigger_log(s.rig)) {
		ogm_text_fprintf(stderr,
		                 "ogm-sim: writing the trigger log %s failed\n",
		                 o->rig.trigger_log);
		rc = 1;
	}
out:
	close_fd(&s.link_c);
	close_fd(&s.ep_c);
	close_fd(&s.pty_m);
	close_fd(&s.pty_s);
	usb_gadget_free(s.usb); /* owns usb_fd */
	gvcam_free(s.gv);
	uvcdev_free(s.uvc);
	ptpcam_free(s.ptp);
	if (s.link_l >= 0) {
		close(s.link_l);
		unlink(o->link_path);
	}
	if (s.ep_l >= 0) {
		close(s.ep_l);
		unlink(o->socket_path);
	}
	free(s.in.data);
	simrig_buf_free(&s.ep_out);
	simrig_free(s.rig);
	return rc;
}
