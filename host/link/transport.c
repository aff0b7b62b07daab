/* transport.c - transport specs, dispatch and the listing of controllers */
#include "link/transport_internal.h"

#include <errno.h>
#include <glob.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "ogm_err.h"
#include "ogm_usb.h" // OGM_USB_VID, OGM_USB_PID

/* Fill t from spec; OGM_ERR_INVAL when it names no known kind. */
static int parse_spec(struct transport *t, const char *spec)
{
	if (strlen(spec) >= sizeof t->spec)
		return OGM_ERR_INVAL;
	strcpy(t->spec, spec);
	if (!strcmp(spec, "usb") || !strncmp(spec, "usb:", 4)) {
		unsigned vid = OGM_USB_VID, pid = OGM_USB_PID;
		char serial[64] = "";
		int n;
		if (spec[3] == ':') {
			n = sscanf(spec + 4, "%4x:%4x%n", &vid, &pid, &n) == 2
			            ? n
			            : -1;
			if (n < 0)
				return OGM_ERR_INVAL;
			if (spec[4 + n] == ':') {
				if (strlen(spec + 5 + n) >= sizeof serial)
					return OGM_ERR_INVAL;
				strcpy(serial, spec + 5 + n);
			} else if (spec[4 + n]) {
				return OGM_ERR_INVAL;
			}
		}
		t->ops = &transport_usb_ops;
		t->vid = (uint16_t)vid;
		t->pid = (uint16_t)pid;
		strcpy(t->serial, serial);
		return OGM_OK;
	}
	if (!strncmp(spec, "serial:", 7) || !strncmp(spec, "/dev/", 5)) {
		t->ops = &transport_serial_ops;
		strcpy(t->path, spec[0] == '/' ? spec : spec + 7);
		return t->path[0] ? OGM_OK : OGM_ERR_INVAL;
	}
	if (!strncmp(spec, "sim:", 4)) {
		t->ops = &transport_sock_ops;
		strcpy(t->path, spec + 4);
		return t->path[0] ? OGM_OK : OGM_ERR_INVAL;
	}
	return OGM_ERR_INVAL;
}

int transport_open(const char *spec, struct transport **out)
{
	struct transport *t = calloc(1, sizeof *t);
	int err;

	*out = NULL;
	if (!t)
		return OGM_ERR_NOMEM;
	t->fd = -1;
	err = parse_spec(t, spec);
	if (!err)
		err = t->ops->open(t);
	if (err) {
		free(t);
		return err;
	}
	t->open = 1;
	*out = t;
	return OGM_OK;
}

void transport_free(struct transport *t)
{
	if (!t)
		return;
	if (t->open)
		t->ops->close(t);
	free(t);
}

int transport_reopen(struct transport *t)
{
	int err;

	if (t->open)
		t->ops->close(t);
	t->open = 0;
	err = t->ops->open(t);
	if (!err)
		t->open = 1;
	return err;
}

ssize_t transport_read(struct transport *t, uint8_t *buf, size_t cap)
{
	ssize_t n;

	if (!t->open)
		return OGM_ERR_DISCONNECTED;
	n = t->ops->read(t, buf, cap);
	if (n == OGM_ERR_DISCONNECTED) {
		t->ops->close(t);
		t->open = 0;
	}
	return n;
}

ssize_t transport_write(struct transport *t, const uint8_t *buf, size_t len)
{
	ssize_t n;

	if (!t->open)
		return OGM_ERR_DISCONNECTED;
	n = t->ops->write(t, buf, len);
	if (n == OGM_ERR_DISCONNECTED) {
		t->ops->close(t);
		t->open = 0;
	}
	return n;
}

int transport_pollfds(struct transport *t, struct pollfd *fds, int max)
{
	return t->open ? t->ops->pollfds(t, fds, max) : 0;
}

int transport_pending(struct transport *t)
{
	return t->open && t->ops->pending ? t->ops->pending(t) : 0;
}

int transport_is_open(const struct transport *t)
{
	return t->open;
}

const char *transport_describe(const struct transport *t)
{
	return t->describe[0] ? t->describe : t->spec;
}

int transport_list(uint16_t vid, uint16_t pid, transport_found_fn fn, void *ctx)
{
	int n = transport_usb_list(vid, pid, fn, ctx), nt = 0;
	glob_t g;

	/* CDC-ACM ttys: a controller flashed with a serial firmware, or a
	 * USB-serial bridge. We cannot tell which are ours without opening
	 * them, so they are listed as candidates. */
	if (glob("/dev/ttyACM*", 0, NULL, &g) == 0) {
		for (size_t i = 0; i < g.gl_pathc; i++) {
			struct transport_found f;
			snprintf(f.spec, sizeof f.spec, "serial:%s",
			         g.gl_pathv[i]);
			snprintf(f.detail, sizeof f.detail, "CDC-ACM tty");
			fn(ctx, &f);
			nt++;
		}
		globfree(&g);
	}
	return n < 0 ? (nt ? nt : n) : n + nt;
}
