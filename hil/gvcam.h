/* gvcam.h - the simulated rig's camera as a GigE Vision camera on
 * loopback, through Aravis' own GigE Vision device (ArvGvFakeCamera)
 *
 * Aravis speaks the real GVCP/GVSP protocols; this module supplies the
 * camera's GenICam description (ExposureTime, Gain in dB, BlackLevel,
 * ExposureAuto/GainAuto, TriggerSelector/Mode/Source/Activation,
 * ExposureMode, Mono16/Mono12p/BayerRG16/BayerRG12p/Mono8, ROI,
 * DeviceTemperature) and fills every frame: the simulated scene at the
 * rig's current state with the exposure, gain and black level the host
 * set, through the simulator's sensor model and noise (simrig_render_now).
 *
 * Threads: Aravis calls the fill from its own thread. The rig belongs to
 * serve.c's single-threaded loop, so the fill only posts a request and
 * waits; the loop sees gvcam_fd() readable and renders in gvcam_serve().
 * While the host waits for a frame it sends no endpoint requests, so
 * virtual time stands still: the frame shows the rig as it is.
 *
 * Faults (the fault script's camera faults it obeys): "late" (the frame
 * leaves that much later, Aravis' thread held), "repeat" (the previous
 * frame's pixels and time stamp under a new frame id), "pixfmt" (a leader
 * naming another pixel format: the device takes the format register for a
 * leader before the fill, so the register is changed after one fill and
 * restored in the next).
 *
 * Aravis is loaded at run time (dlopen), so ogm-sim's binary links no
 * camera library (and libusb, which Aravis pulls in for USB3 Vision).
 * Hardware triggering is not simulated: with TriggerSource=LineN the
 * Aravis device sends no frames at all.
 */
#ifndef HIL_GVCAM_H
#define HIL_GVCAM_H

#include <stddef.h>

struct simrig;
struct gvcam;

/* Serve on iface (an IPv4 address, "127.0.0.1") with serial number
 * serial; the sensor is twice the rig camera's size in each axis (Bayer
 * 2x2 superpixels = the rig camera's pixels). OGM_OK, or an error with a
 * message in err (no libaravis-0.8, the port taken). */
int gvcam_new(struct simrig *rig, const char *iface, const char *serial,
              struct gvcam **out, char *err, size_t errlen);
void gvcam_free(struct gvcam *g);
/* Readable when a frame is to be rendered. */
int gvcam_fd(const struct gvcam *g);
/* Render the pending frame (if any) in the caller's thread. */
void gvcam_serve(struct gvcam *g);

#endif /* HIL_GVCAM_H */
