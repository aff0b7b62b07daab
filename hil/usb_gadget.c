/* usb_gadget.c - configfs + FunctionFS gadget carrying the controller link */
#include "usb_gadget.h"

#include <errno.h>
#include <fcntl.h>
#include <linux/usb/ch9.h>
#include <linux/usb/functionfs.h>
#include <poll.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mount.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include "ogm_err.h"
#include "ogm_usb.h" // OGM_USB_VID, OGM_USB_PID, OGM_USB_CLASS

#define CONFIGFS "/sys/kernel/config/usb_gadget"
#define HS_PACKET 512 /* bulk max packet at high speed */

struct usb_gadget {
	char name[32];
	char udc[64];
	char dir[256];   /* configfs gadget directory */
	char mount[256]; /* FunctionFS mount point */
	int mounted;
	int ep0, ep_out, ep_in; /* FunctionFS files */
	int sock[2];            /* [0] the caller's end, [1] the threads' */
	int wake[2];            /* wakes the ep0 thread on free */
	atomic_int enabled;
	atomic_int stop;
	pthread_mutex_t lock;
	pthread_cond_t changed; /* enabled or stop changed */
	pthread_t t_ep0, t_rx, t_tx;
	int threads;
};

/* The descriptors FunctionFS needs: the interface and its two bulk
 * endpoints, at full and high speed (dummy_hcd may run at either). */
struct ffs_speed_descs {
	struct usb_interface_descriptor intf;
	struct usb_endpoint_descriptor_no_audio out;
	struct usb_endpoint_descriptor_no_audio in;
} __attribute__((packed));

struct ffs_descs {
	struct usb_functionfs_descs_head_v2 head;
	uint32_t fs_count, hs_count;
	struct ffs_speed_descs fs, hs;
} __attribute__((packed));

#define IFACE_STR OGM_USB_PRODUCT
struct ffs_strings {
	struct usb_functionfs_strings_head head;
	uint16_t lang;
	char str[sizeof(IFACE_STR)];
} __attribute__((packed));

static void speed_descs(struct ffs_speed_descs *d, uint16_t packet)
{
	d->intf = (struct usb_interface_descriptor){
	        .bLength = sizeof(d->intf),
	        .bDescriptorType = USB_DT_INTERFACE,
	        .bInterfaceNumber = OGM_USB_INTERFACE,
	        .bNumEndpoints = 2,
	        .bInterfaceClass = OGM_USB_CLASS,
	        .bInterfaceSubClass = OGM_USB_SUBCLASS,
	        .bInterfaceProtocol = OGM_USB_PROTOCOL,
	        .iInterface = 1,
	};
	/* The UDC assigns the real endpoint addresses; the host finds the
	 * bulk pair from the interface descriptor, as it must for any
	 * device. */
	d->out = (struct usb_endpoint_descriptor_no_audio){
	        .bLength = sizeof(d->out),
	        .bDescriptorType = USB_DT_ENDPOINT,
	        .bEndpointAddress = OGM_USB_EP_OUT,
	        .bmAttributes = USB_ENDPOINT_XFER_BULK,
	        .wMaxPacketSize = packet,
	};
	d->in = d->out;
	d->in.bEndpointAddress = OGM_USB_EP_IN;
}

/* dir/sub into buf; OGM_ERR_RANGE if it does not fit. */
static int join(char *buf, size_t len, const char *dir, const char *sub)
{
	int n = snprintf(buf, len, "%s/%s", dir, sub);

	return n < 0 || (size_t)n >= len ? OGM_ERR_RANGE : OGM_OK;
}

static int write_attr(const char *dir, const char *attr, const char *val)
{
	char path[1024];
	int fd, n;

	if (join(path, sizeof(path), dir, attr))
		return OGM_ERR_RANGE;
	fd = open(path, O_WRONLY);
	if (fd < 0) {
		fprintf(stderr, "ogm-sim: usb: %s: %s\n", path,
		        strerror(errno));
		return OGM_ERR_IO;
	}
	n = (int)write(fd, val, strlen(val));
	close(fd);
	if (n != (int)strlen(val)) {
		fprintf(stderr, "ogm-sim: usb: writing '%s' to %s failed: %s\n",
		        val, path, strerror(errno));
		return OGM_ERR_IO;
	}
	return OGM_OK;
}

static int mkdirs(const char *base, const char *sub)
{
	char path[1024];

	if (join(path, sizeof(path), base, sub))
		return OGM_ERR_RANGE;
	if (mkdir(path, 0755) && errno != EEXIST) {
		fprintf(stderr, "ogm-sim: usb: mkdir %s: %s\n", path,
		        strerror(errno));
		return OGM_ERR_IO;
	}
	return OGM_OK;
}

/* The gadget's device-level identity in configfs. */
static int make_configfs(struct usb_gadget *g, const char *serial)
{
	char v[64], path[1024], target[1024];
	int err = OGM_OK;

	if (mkdir(g->dir, 0755) && errno != EEXIST) {
		fprintf(stderr,
		        "ogm-sim: usb: mkdir %s: %s (configfs mounted? "
		        "libcomposite loaded?)\n",
		        g->dir, strerror(errno));
		return OGM_ERR_NODEV;
	}
	snprintf(v, sizeof(v), "0x%04x", OGM_USB_VID);
	err |= write_attr(g->dir, "idVendor", v);
	snprintf(v, sizeof(v), "0x%04x", OGM_USB_PID);
	err |= write_attr(g->dir, "idProduct", v);
	snprintf(v, sizeof(v), "0x%04x", OGM_USB_BCD_DEVICE);
	err |= write_attr(g->dir, "bcdDevice", v);
	snprintf(v, sizeof(v), "0x%04x", OGM_USB_BCD_USB);
	err |= write_attr(g->dir, "bcdUSB", v);
	err |= mkdirs(g->dir, "strings/0x409");
	err |= write_attr(g->dir, "strings/0x409/manufacturer",
	                  OGM_USB_MANUFACTURER);
	err |= write_attr(g->dir, "strings/0x409/product", OGM_USB_PRODUCT);
	err |= write_attr(g->dir, "strings/0x409/serialnumber", serial);
	err |= mkdirs(g->dir, "configs/c.1");
	snprintf(v, sizeof(v), "%d", OGM_USB_MAX_POWER_MA);
	err |= write_attr(g->dir, "configs/c.1/MaxPower", v);
	snprintf(path, sizeof(path), "functions/ffs.%s", g->name);
	err |= mkdirs(g->dir, path);
	if (err)
		return OGM_ERR_IO;
	snprintf(target, sizeof(target), "%s/functions/ffs.%s", g->dir,
	         g->name);
	snprintf(path, sizeof(path), "%s/configs/c.1/ffs.%s", g->dir, g->name);
	if (symlink(target, path) && errno != EEXIST) {
		fprintf(stderr, "ogm-sim: usb: link %s: %s\n", path,
		        strerror(errno));
		return OGM_ERR_IO;
	}
	return OGM_OK;
}

/* Mount FunctionFS, hand it the descriptors, open the endpoint files. */
static int make_functionfs(struct usb_gadget *g)
{
	struct ffs_descs d = {0};
	struct ffs_strings s = {0};
	char path[1024];

	snprintf(g->mount, sizeof(g->mount), "/tmp/ogm-ffs-%s", g->name);
	if (mkdir(g->mount, 0755) && errno != EEXIST)
		return OGM_ERR_IO;
	if (mount(g->name, g->mount, "functionfs", 0, NULL)) {
		fprintf(stderr, "ogm-sim: usb: mount functionfs: %s\n",
		        strerror(errno));
		return OGM_ERR_NODEV;
	}
	g->mounted = 1;
	snprintf(path, sizeof(path), "%s/ep0", g->mount);
	g->ep0 = open(path, O_RDWR);
	if (g->ep0 < 0)
		return OGM_ERR_IO;
	d.head.magic = FUNCTIONFS_DESCRIPTORS_MAGIC_V2;
	d.head.length = sizeof(d);
	d.head.flags = FUNCTIONFS_HAS_FS_DESC | FUNCTIONFS_HAS_HS_DESC;
	d.fs_count = d.hs_count = 3;
	speed_descs(&d.fs, OGM_USB_PACKET);
	speed_descs(&d.hs, HS_PACKET);
	s.head.magic = FUNCTIONFS_STRINGS_MAGIC;
	s.head.length = sizeof(s);
	s.head.str_count = 1;
	s.head.lang_count = 1;
	s.lang = OGM_USB_LANGID;
	memcpy(s.str, IFACE_STR, sizeof(IFACE_STR));
	if (write(g->ep0, &d, sizeof(d)) != sizeof(d) ||
	    write(g->ep0, &s, sizeof(s)) != sizeof(s)) {
		fprintf(stderr,
		        "ogm-sim: usb: FunctionFS refused descriptors: "
		        "%s\n",
		        strerror(errno));
		return OGM_ERR_IO;
	}
	/* Endpoint files appear in descriptor order: ep1 = OUT, ep2 = IN. */
	snprintf(path, sizeof(path), "%s/ep1", g->mount);
	g->ep_out = open(path, O_RDWR);
	snprintf(path, sizeof(path), "%s/ep2", g->mount);
	g->ep_in = open(path, O_RDWR);
	return g->ep_out < 0 || g->ep_in < 0 ? OGM_ERR_IO : OGM_OK;
}

static void set_enabled(struct usb_gadget *g, int on)
{
	pthread_mutex_lock(&g->lock);
	atomic_store(&g->enabled, on);
	pthread_cond_broadcast(&g->changed);
	pthread_mutex_unlock(&g->lock);
}

/* Waits until the host enables the interface; 0 when stopping. */
static int wait_enabled(struct usb_gadget *g)
{
	pthread_mutex_lock(&g->lock);
	while (!atomic_load(&g->enabled) && !atomic_load(&g->stop))
		pthread_cond_wait(&g->changed, &g->lock);
	pthread_mutex_unlock(&g->lock);
	return !atomic_load(&g->stop);
}

/* ep0: FunctionFS events; control requests to the interface are answered
 * with a zero-length status (the link has no vendor requests). */
static void *ep0_thread(void *arg)
{
	struct usb_gadget *g = arg;
	struct usb_functionfs_event ev[4];
	struct pollfd p[2] = {{g->ep0, POLLIN, 0}, {g->wake[0], POLLIN, 0}};

	while (!atomic_load(&g->stop)) {
		if (poll(p, 2, -1) < 0 && errno != EINTR)
			break;
		if (p[1].revents)
			break;
		if (!(p[0].revents & POLLIN))
			continue;
		ssize_t n = read(g->ep0, ev, sizeof(ev));
		if (n < 0) {
			if (errno == EINTR || errno == EAGAIN)
				continue;
			break;
		}
		for (size_t i = 0; i < (size_t)n / sizeof(ev[0]); i++) {
			switch (ev[i].type) {
			case FUNCTIONFS_ENABLE:
				set_enabled(g, 1);
				break;
			case FUNCTIONFS_DISABLE:
			case FUNCTIONFS_UNBIND:
			case FUNCTIONFS_SUSPEND:
				set_enabled(g, 0);
				break;
			case FUNCTIONFS_SETUP:
				if (ev[i].u.setup.bRequestType & USB_DIR_IN) {
					if (write(g->ep0, NULL, 0) < 0)
						(void)0; /* host gave up */
				} else if (read(g->ep0, NULL, 0) < 0) {
					(void)0;
				}
				break;
			default:
				break;
			}
		}
	}
	return NULL;
}

/* Host -> controller bytes. */
static void *rx_thread(void *arg)
{
	struct usb_gadget *g = arg;
	uint8_t buf[HS_PACKET];

	while (wait_enabled(g)) {
		ssize_t n = read(g->ep_out, buf, sizeof(buf));
		if (n > 0) {
			if (write(g->sock[1], buf, (size_t)n) < 0 &&
			    errno != EAGAIN)
				break;
		} else if (n < 0 && errno != EINTR) {
			/* Disabled under us (unplug): wait for ENABLE. */
			usleep(1000);
		}
	}
	return NULL;
}

/* Controller -> host bytes; dropped while unplugged. */
static void *tx_thread(void *arg)
{
	struct usb_gadget *g = arg;
	uint8_t buf[OGM_USB_PACKET * 4];

	for (;;) {
		ssize_t n = read(g->sock[1], buf, sizeof(buf));
		if (n <= 0) {
			if (n < 0 && errno == EINTR)
				continue;
			break; /* caller closed its end: stopping */
		}
		if (atomic_load(&g->enabled) &&
		    write(g->ep_in, buf, (size_t)n) < 0 && errno != ESHUTDOWN)
			usleep(1000);
	}
	return NULL;
}

int usb_gadget_bind(struct usb_gadget *g)
{
	return write_attr(g->dir, "UDC", g->udc);
}

int usb_gadget_unbind(struct usb_gadget *g)
{
	int err = write_attr(g->dir, "UDC", "\n");

	set_enabled(g, 0);
	return err;
}

int usb_gadget_new(struct usb_gadget **out, const char *name, const char *udc,
                   const char *serial)
{
	struct usb_gadget *g = calloc(1, sizeof(*g));
	int err;

	*out = NULL;
	if (!g)
		return OGM_ERR_NOMEM;
	g->ep0 = g->ep_out = g->ep_in = -1;
	g->sock[0] = g->sock[1] = g->wake[0] = g->wake[1] = -1;
	pthread_mutex_init(&g->lock, NULL);
	pthread_cond_init(&g->changed, NULL);
	snprintf(g->name, sizeof(g->name), "%s", name);
	snprintf(g->udc, sizeof(g->udc), "%s", udc);
	snprintf(g->dir, sizeof(g->dir), CONFIGFS "/%s", name);
	err = make_configfs(g, serial);
	if (!err)
		err = make_functionfs(g);
	if (!err &&
	    (socketpair(AF_UNIX, SOCK_STREAM, 0, g->sock) || pipe(g->wake)))
		err = OGM_ERR_IO;
	if (!err) {
		pthread_create(&g->t_ep0, NULL, ep0_thread, g);
		pthread_create(&g->t_rx, NULL, rx_thread, g);
		pthread_create(&g->t_tx, NULL, tx_thread, g);
		g->threads = 1;
		err = usb_gadget_bind(g);
	}
	if (err) {
		usb_gadget_free(g);
		return err;
	}
	*out = g;
	return OGM_OK;
}

int usb_gadget_fd(const struct usb_gadget *g)
{
	return g->sock[0];
}

int usb_gadget_enabled(const struct usb_gadget *g)
{
	return atomic_load(&((struct usb_gadget *)g)->enabled);
}

static void unlink_attr(const char *dir, const char *sub)
{
	char path[1024];

	if (join(path, sizeof(path), dir, sub))
		return;
	unlink(path);
}

static void rmdir_attr(const char *dir, const char *sub)
{
	char path[1024];

	if (join(path, sizeof(path), dir, sub))
		return;
	rmdir(path);
}

void usb_gadget_free(struct usb_gadget *g)
{
	char sub[128];

	if (!g)
		return;
	if (g->threads) {
		atomic_store(&g->stop, 1);
		usb_gadget_unbind(g); /* fails pending endpoint I/O */
		shutdown(g->sock[0], SHUT_RDWR);
		if (write(g->wake[1], "x", 1) < 0)
			(void)0;
		pthread_join(g->t_ep0, NULL);
		pthread_join(g->t_rx, NULL);
		pthread_join(g->t_tx, NULL);
	}
	for (int *fd = &g->ep0; fd <= &g->ep_in; fd++)
		if (*fd >= 0)
			close(*fd);
	for (int i = 0; i < 2; i++) {
		if (g->sock[i] >= 0)
			close(g->sock[i]);
		if (g->wake[i] >= 0)
			close(g->wake[i]);
	}
	if (g->mounted)
		umount(g->mount);
	rmdir(g->mount);
	/* configfs is torn down in the reverse order of its creation. */
	snprintf(sub, sizeof(sub), "configs/c.1/ffs.%s", g->name);
	unlink_attr(g->dir, sub);
	rmdir_attr(g->dir, "configs/c.1/strings/0x409");
	rmdir_attr(g->dir, "configs/c.1");
	snprintf(sub, sizeof(sub), "functions/ffs.%s", g->name);
	rmdir_attr(g->dir, sub);
	rmdir_attr(g->dir, "strings/0x409");
	rmdir(g->dir);
	pthread_mutex_destroy(&g->lock);
	pthread_cond_destroy(&g->changed);
	free(g);
}
