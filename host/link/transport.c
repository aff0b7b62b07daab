/* transport.c - transport specs, dispatch and the listing of controllers
 *
 * Picks the transport by the spec's kind and forwards through its
 * operations (internal.h); the transports never call back here.
 */
#include "link/internal.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ogm_err.h"
#include "ogm_usb.h" // OGM_USB_VID, OGM_USB_PID

/* Open t's device; on failure t->errmsg says where and why. */
static int open_device(struct transport *t)
{
	int err;

	t->errmsg[0] = 0;
	err = t->ops->open(t);
	if (err && t->errmsg[0]) {
		char why[sizeof t->errmsg];
		snprintf(why, sizeof why, "%s", t->errmsg);
		transport_fail(t, err, "no controller at %s: %s", t->spec, why);
	} else if (err) {
		transport_fail(t, err, "no controller at %s: %s", t->spec,
		               ogm_strerror(err));
	}
	return err;
}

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

int transport_open(const char *spec, struct transport **out, char *msg,
                   size_t len)
{
	struct transport *t = calloc(1, sizeof *t);
	int err;

	*out = NULL;
	if (!t)
		return ogm_errmsg_set(msg, len, OGM_ERR_NOMEM,
		                      "controller %s: out of memory", spec);
	t->fd = -1;
	err = parse_spec(t, spec);
	if (err) {
		free(t);
		return ogm_errmsg_set(msg, len, err,
		                      "'%s' is not a controller (use usb, "
		                      "usb:VID:PID[:SERIAL], "
		                      "serial:/dev/ttyACM0 or sim:PATH)",
		                      spec);
	}
	err = open_device(t);
	if (err) {
		ogm_errmsg_set(msg, len, err, "%s", t->errmsg);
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
	err = open_device(t);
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

const char *transport_errmsg(const struct transport *t)
{
	return t->errmsg;
}

const char *transport_describe(const struct transport *t)
{
	return t->describe[0] ? t->describe : t->spec;
}

/* Every kind, in the order transport_list() reports them. */
static const struct transport_ops *const kinds[] = {
        &transport_usb_ops,
        &transport_serial_ops,
        &transport_sock_ops,
};

int transport_list(uint16_t vid, uint16_t pid, transport_found_fn fn, void *ctx)
{
	int total = 0, err = 0;

	for (size_t k = 0; k < sizeof kinds / sizeof kinds[0]; k++) {
		int n = kinds[k]->list ? kinds[k]->list(vid, pid, fn, ctx) : 0;
		if (n >= 0)
			total += n;
		else if (!err)
			err = n;
	}
	/* A kind that could not be enumerated is an error only when
	 * nothing was found at all. */
	return total ? total : err;
}
