/* usb_loopback.c - VM test: ogm-sim's USB gadget against libusb on a real
 * kernel (dummy_hcd + configfs + FunctionFS)
 *
 * The gadget side echoes every byte back; the host side finds the device by
 * the controller's VID:PID (protocol/ogm_usb.h), finds the bulk pair from
 * the interface descriptor, and checks that 64 KiB of patterned data come
 * back intact, that an unbind (unplug) is seen as LIBUSB_ERROR_NO_DEVICE,
 * and that after a rebind the device is found and works again.
 * Usage: usb_loopback UDC   (run as root inside tests/vm)
 */
#include <libusb-1.0/libusb.h>
#include <poll.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "ogm_usb.h"
#include "usb_gadget.h"

#include "../check.h"

#define TOTAL (64 * 1024)

struct echo_args {
	struct usb_gadget *g;
	int ctl;
};

/* The device side: echoes the link's bytes, and unplugs/replugs on 'u'/'b'
 * from the control pipe ('q' ends it). A thread, not a child process: the
 * gadget's bridge threads live in this process. */
static void *echo_thread(void *arg)
{
	struct usb_gadget *g = ((struct echo_args *)arg)->g;
	int ctl = ((struct echo_args *)arg)->ctl;
	uint8_t buf[4096];
	struct pollfd p[2] = {{usb_gadget_fd(g), POLLIN, 0}, {ctl, POLLIN, 0}};

	for (;;) {
		if (poll(p, 2, -1) < 0)
			continue;
		if (p[1].revents & POLLIN) {
			char c;
			if (read(ctl, &c, 1) != 1 || c == 'q')
				return NULL;
			if (c == 'u')
				usb_gadget_unbind(g);
			if (c == 'b')
				usb_gadget_bind(g);
			continue;
		}
		ssize_t n = read(p[0].fd, buf, sizeof(buf));
		if (n <= 0 || write(p[0].fd, buf, (size_t)n) != n)
			return NULL;
	}
}

struct dev {
	libusb_device_handle *h;
	uint8_t ep_in, ep_out;
};

/* Finds the bulk pair from the interface descriptor and claims it. */
static int setup_dev(struct dev *d)
{
	struct libusb_config_descriptor *cfg;
	int r = libusb_get_active_config_descriptor(libusb_get_device(d->h),
	                                            &cfg);
	if (r)
		return r;
	const struct libusb_interface_descriptor *alt =
	        &cfg->interface[0].altsetting[0];
	CHECK(alt->bInterfaceClass == OGM_USB_CLASS, "class 0x%02x",
	      alt->bInterfaceClass);
	d->ep_in = d->ep_out = 0;
	for (int i = 0; i < alt->bNumEndpoints; i++) {
		const struct libusb_endpoint_descriptor *e = &alt->endpoint[i];
		if ((e->bmAttributes & 3) != LIBUSB_TRANSFER_TYPE_BULK)
			continue;
		if (e->bEndpointAddress & LIBUSB_ENDPOINT_IN)
			d->ep_in = e->bEndpointAddress;
		else
			d->ep_out = e->bEndpointAddress;
	}
	libusb_free_config_descriptor(cfg);
	if (!d->ep_in || !d->ep_out)
		return LIBUSB_ERROR_NOT_FOUND;
	return libusb_claim_interface(d->h, OGM_USB_INTERFACE);
}

/* Opens the controller by VID:PID, ready for transfers. Each try makes a
 * new libusb context: without udevd (as in the VM, and on some lab PCs)
 * libusb learns of new devices only when a context scans sysfs. */
static int open_dev(libusb_context **ctx, struct dev *d, int wait_ms)
{
	int r = LIBUSB_ERROR_NO_DEVICE;

	for (int t = 0; t < wait_ms; t += 50) {
		if (d->h)
			libusb_close(d->h);
		d->h = NULL;
		if (*ctx)
			libusb_exit(*ctx);
		*ctx = NULL;
		if (libusb_init(ctx))
			return -1;
		d->h = libusb_open_device_with_vid_pid(*ctx, OGM_USB_VID,
		                                       OGM_USB_PID);
		if (d->h && (r = setup_dev(d)) == 0)
			return 0;
		usleep(50000);
	}
	fprintf(stderr, "usb_loopback: open: %s\n", libusb_error_name(r));
	return -1;
}

/* Sends len patterned bytes and reads them back; returns bytes verified. */
static int echo(struct dev *d, int len, int seed)
{
	static uint8_t tx[TOTAL], rx[TOTAL];
	int sent = 0, got = 0, n;

	for (int i = 0; i < len; i++)
		tx[i] = (uint8_t)(i * 7 + seed);
	while (got < len) {
		if (sent < len) {
			int chunk = len - sent > 1000 ? 1000 : len - sent;
			if (libusb_bulk_transfer(d->h, d->ep_out, tx + sent,
			                         chunk, &n, 1000))
				return got;
			sent += n;
		}
		if (libusb_bulk_transfer(d->h, d->ep_in, rx + got,
		                         (int)sizeof(rx) - got, &n, 200) &&
		    n == 0 && sent >= len)
			return got;
		got += n;
	}
	return memcmp(tx, rx, (size_t)len) ? -1 : got;
}

int main(int argc, char **argv)
{
	const char *udc = argc > 1 ? argv[1] : "dummy_udc.0";
	struct usb_gadget *g;
	int ctl[2];
	libusb_context *ctx = NULL;
	struct dev d = {0};

	if (pipe(ctl))
		return 1;
	if (usb_gadget_new(&g, "ogmtest", udc, "VMTEST0001")) {
		fprintf(stderr, "usb_loopback: cannot create the gadget\n");
		return 1;
	}
	struct echo_args ea = {g, ctl[0]};
	pthread_t device;
	pthread_create(&device, NULL, echo_thread, &ea);

	CHECK(open_dev(&ctx, &d, 5000) == 0, "device %04x:%04x not found",
	      OGM_USB_VID, OGM_USB_PID);
	if (d.h) {
		unsigned char s[64];
		struct libusb_device_descriptor dd;
		libusb_get_device_descriptor(libusb_get_device(d.h), &dd);
		CHECK(libusb_get_string_descriptor_ascii(d.h, dd.iProduct, s,
		                                         sizeof(s)) > 0 &&
		              !strcmp((char *)s, OGM_USB_PRODUCT),
		      "product string '%s'", s);
		int n = echo(&d, TOTAL, 1);
		CHECK(n == TOTAL, "echo returned %d of %d bytes", n, TOTAL);
		printf("usb_loopback: %d bytes echoed, endpoints out 0x%02x in "
		       "0x%02x\n",
		       n, d.ep_out, d.ep_in);

		/* Unplug: the open handle must report the device gone. */
		if (write(ctl[1], "u", 1) != 1)
			check_failures++;
		usleep(300000);
		uint8_t b = 0;
		int m, r = libusb_bulk_transfer(d.h, d.ep_out, &b, 1, &m, 500);
		CHECK(r == LIBUSB_ERROR_NO_DEVICE || r == LIBUSB_ERROR_IO,
		      "after unbind: %s", libusb_error_name(r));
		libusb_close(d.h);
		d.h = NULL;

		/* Replug: found again by VID:PID and works. */
		if (write(ctl[1], "b", 1) != 1)
			check_failures++;
		CHECK(open_dev(&ctx, &d, 5000) == 0, "not found after rebind");
		if (d.h) {
			n = echo(&d, 4096, 2);
			CHECK(n == 4096, "echo after rebind: %d", n);
			libusb_release_interface(d.h, OGM_USB_INTERFACE);
			libusb_close(d.h);
		}
	}
	if (ctx)
		libusb_exit(ctx);
	if (write(ctl[1], "q", 1) != 1)
		check_failures++;
	pthread_join(device, NULL);
	usb_gadget_free(g);
	printf("usb_loopback: %s\n", check_failures ? "FAILED" : "ok");
	return check_report();
}
