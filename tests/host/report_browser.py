#!/usr/bin/env python3
"""report_browser.py - `ogm report` in a real browser (headless Chromium
through Debian's chromium-driver and python3-selenium).

Kind: peer-implementation test for the page's rendering and scripting (the
browser, its CSP enforcement and file:// rules are not ours), our-code-only
for the numbers, which are checked against summary.json written by
`ogm separate` (not by the report).

Usage: report_browser.py REPORT_DIR SEPARATED_DIR SHOT_DIR [EVAL_DIR TRUTH_DIR]

Opens REPORT_DIR/index.html from file:// and checks: no console error, no
CSP violation, the page's own error list empty; every canvas drawn
(non-blank); the relighting viewer at two directions shows each
direction's data (its image mean equals that direction's input_mean and
specular means in summary.json, and the two differ); the region selector
(a mouse drag in the component images) changes the hemisphere maps and
their region text; zoom changes the drawn image. With EVAL_DIR (`ogm
evaluate --truth`) and TRUTH_DIR (`ogm-sim truth`), the truth section: its
panels and error maps drawn, the truth panels' channel means equal the
truth's own summary.json (diffuse) and evaluate's per-direction truth mean
at the panel direction (specular), and the page's scores (computed by the
report) equal the ones `ogm evaluate --truth` wrote. Screenshots of the
whole page and of each section go to SHOT_DIR.
"""
import json
import os
import sys
import time

from selenium import webdriver
from selenium.webdriver.common.action_chains import ActionChains
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By
from selenium.webdriver.support.ui import Select

failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def close(a, b, rel):
    return abs(a - b) <= rel * max(abs(a), abs(b), 1e-3)


def canvas_stats(drv, cid):
    """(number of distinct colours, sum of pixel values) of a canvas."""
    return drv.execute_script("""
        var c = document.getElementById(arguments[0]);
        if (!c) return null;
        var d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        var seen = {}, n = 0, s = 0;
        for (var i = 0; i < d.length; i += 4) {
          var k = d[i] + ',' + d[i+1] + ',' + d[i+2] + ',' + d[i+3];
          if (!seen[k]) { seen[k] = 1; n++; }
          s += d[i] + d[i+1] + d[i+2];
        }
        return [n, s];""", cid)


def wait_ready(drv, what):
    for _ in range(200):
        if drv.execute_script("return window.OGM && OGM.ready"):
            return True
        time.sleep(0.05)
    check(False, what + ": page ready (OGM.ready)")
    return False


def wait_dir(drv, index):
    for _ in range(200):
        d = drv.find_element(By.ID, "relight-file").get_attribute("data-dir")
        if d == str(index):
            return True
        time.sleep(0.05)
    return False


def shot(drv, shots, name, element_id=None):
    path = os.path.join(shots, name + ".png")
    if element_id:
        drv.find_element(By.ID, element_id).screenshot(path)
    else:
        drv.save_screenshot(path)
    print("     screenshot " + path)


def check_truth(drv, summary, ev_dir, truth_dir):
    """The truth section against evaluate's and the truth's own files."""
    ev = json.load(open(os.path.join(ev_dir, "evaluation.json")))
    ts = json.load(open(os.path.join(truth_dir, "summary.json")))

    def means(cid):
        v = drv.find_element(By.ID, cid).get_attribute("data-means")
        return [float(x) for x in v.split(",")] if v else None

    bd = means("truth-t-body_diffuse")
    check(bd and all(close(a, b, 1e-5) for a, b in
                     zip(bd, ts["mean"]["body_diffuse"])),
          "truth: body diffuse panel means %s = truth summary %s" %
          (bd, ts["mean"]["body_diffuse"]))
    ld = means("truth-t-light_diffuse")
    check(ld and close(ld[0], ts["mean"]["light_diffuse"], 1e-5),
          "truth: light diffuse panel mean %s = truth summary %s" %
          (ld, ts["mean"]["light_diffuse"]))
    # the specular truth at the panel direction: evaluate's mean of
    # (R+G+B)/3 of body + light specular truth there
    meta = drv.execute_script("return OGM.data.meta")
    d = summary["directions"][meta["panel"]]
    row = [r for r in ev["per_direction"]
           if r["theta_deg"] == d["theta_deg"] and
           r["phi_deg"] == d["phi_deg"]][0]
    bs, ls = means("truth-t-body_specular"), means("truth-t-light_specular")
    spec = sum(bs) / 3 + ls[0]
    check(close(spec, row["specular_true"], 1e-5),
          "truth: specular panels at (%g, %g): %g = evaluate's %g" %
          (d["theta_deg"], d["phi_deg"], spec, row["specular_true"]))
    ours = means("truth-o-body_specular")
    check(all(close(a, b, 1e-5) for a, b in
              zip(ours, d["body_specular_mean"])),
          "truth: our body specular panel = summary %s" %
          d["body_specular_mean"])
    # the page's scores against evaluate's
    n = 0
    for comp in ("body_diffuse", "light_diffuse", "body_specular",
                 "light_specular"):
        ref = ev["truth"]["ours"][comp]
        for stat in ("bias", "rmse", "relative_rmse"):
            td = drv.find_elements(By.CSS_SELECTOR,
                                   'td[data-comp="%s"][data-ch="all"]'
                                   '[data-stat="%s"]' % (comp, stat))
            v = float(td[0].get_attribute("data-value")) if td else None
            ok = v is not None and close(v, ref[stat], 1e-4)
            n += ok
            if not ok:
                check(False, "truth score %s %s: page %s, evaluate %s" %
                      (comp, stat, v, ref[stat]))
        if comp in ("body_diffuse", "body_specular"):
            for ch in "RGB":
                refc = ev["truth"]["ours_per_channel"][comp][ch]
                td = drv.find_elements(By.CSS_SELECTOR,
                                       'td[data-comp="%s"][data-ch="%s"]'
                                       '[data-stat="relative_rmse"]' %
                                       (comp, ch))
                v = float(td[0].get_attribute("data-value")) if td else None
                ok = v is not None and close(v, refc["relative_rmse"], 1e-4)
                n += ok
                if not ok:
                    check(False, "truth rRMSE %s %s: page %s, evaluate %s" %
                          (comp, ch, v, refc["relative_rmse"]))
    check(n == 4 * 3 + 2 * 3, "truth: %d scores equal evaluate's" % n)
    # the error map follows the channel choice
    e0 = canvas_stats(drv, "truth-e-body_specular")[1]
    Select(drv.find_element(By.ID, "truth-channel")).select_by_value("2")
    check(canvas_stats(drv, "truth-e-body_specular")[1] != e0,
          "truth: the error map changes with the channel")
    Select(drv.find_element(By.ID, "truth-channel")).select_by_value("mean")


def main():
    rep, sep, shots = sys.argv[1:4]
    os.makedirs(shots, exist_ok=True)
    summary = json.load(open(os.path.join(sep, "summary.json")))
    dirs = summary["directions"]
    opts = webdriver.ChromeOptions()
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu",
              "--window-size=1500,1200", "--disable-dev-shm-usage"):
        opts.add_argument(a)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    service = Service(executable_path="/usr/bin/chromedriver")
    drv = webdriver.Chrome(service=service, options=opts)
    try:
        drv.get("file://" + os.path.abspath(rep) + "/index.html")
        if not wait_ready(drv, "load"):
            print(drv.execute_script("return OGM && OGM.errors"))
            return
        # every figure drawn: canvases non-blank
        ids = drv.execute_script(
            "return Array.prototype.map.call("
            "document.querySelectorAll('canvas[id]'), c => c.id)")
        check(len(ids) >= 12, "page has %d figures with ids" % len(ids))
        for cid in ids:
            st = canvas_stats(drv, cid)
            # a uniform image only where the page says it is flat
            cap = drv.execute_script(
                "var f = document.getElementById(arguments[0])"
                ".closest('figure'); return f ? f.textContent : ''", cid)
            check(st and (st[0] >= 3 or (st[0] >= 1 and
                                         ("flat at this scale" in cap or
                                          "uniform: every pixel" in cap))),
                  "canvas %s drawn (%s colours)" % (cid, st and st[0]))
        nbars = drv.execute_script(
            "return document.querySelectorAll('canvas.cbar').length")
        check(nbars >= 8, "colour bars drawn (%d)" % nbars)

        if len(sys.argv) > 5:
            check_truth(drv, summary, sys.argv[4], sys.argv[5])
            shot(drv, shots, "truth", "truth")

        # the relighting viewer at two directions: the right file's data
        shown = []
        # the panel direction aside, the one with the brightest specular
        spec = max(range(len(dirs)), key=lambda k:
                   sum(dirs[k]["body_specular_mean"]) +
                   dirs[k]["light_specular_mean"] -
                   (1e9 if dirs[k]["theta_deg"] == 0 else 0))
        for i in (0, spec):
            d = dirs[i]
            Select(drv.find_element(By.ID, "relight-theta")).select_by_value(
                "%g" % d["theta_deg"])
            Select(drv.find_element(By.ID, "relight-phi")).select_by_value(
                "%g" % d["phi_deg"])
            check(wait_dir(drv, i), "relight: direction %d (%s) shown" %
                  (i, d["file"]))
            info = drv.find_element(By.ID, "relight-file")
            check(info.get_attribute("data-file") == d["file"],
                  "relight: file name %s" % d["file"])
            mm = info.get_attribute("data-mean-measured")
            if mm:
                mm = [float(x) for x in mm.split(",")]
                check(all(close(a, b, 3e-3) for a, b in
                          zip(mm, d["input_mean"])),
                      "relight: measured mean %s = summary %s" %
                      (mm, d["input_mean"]))
            bs = [float(x) for x in
                  info.get_attribute("data-mean-body-specular").split(",")]
            check(all(close(a, b, 3e-3) for a, b in
                      zip(bs, d["body_specular_mean"])),
                  "relight: body specular mean %s = summary %s" %
                  (bs, d["body_specular_mean"]))
            ls = float(info.get_attribute("data-mean-light-specular"))
            check(close(ls, d["light_specular_mean"], 3e-3),
                  "relight: light specular mean %g = summary %g" %
                  (ls, d["light_specular_mean"]))
            shown.append(canvas_stats(drv, "relight-body_specular")[1])
            shot(drv, shots, "relight_%d" % i, "relight")
        check(shown[0] != shown[1],
              "relight: the drawn image changed with the direction")
        # a click on a hemisphere map's centre selects θ = 0
        hm = drv.find_element(By.ID, "hemi-ls")
        drv.execute_script("arguments[0].scrollIntoView()", hm)
        ActionChains(drv).move_to_element_with_offset(hm, 0, 0).click() \
            .perform()
        zero = [k for k, d in enumerate(dirs) if d["theta_deg"] == 0]
        check(wait_dir(drv, zero[0]), "relight: a click on the hemisphere "
              "centre picks θ = 0 (shown: %s)" % drv.find_element(
                  By.ID, "relight-file").get_attribute("data-dir"))

        # region selector: drag in the component images
        region0 = drv.find_element(By.ID, "hemi-region").text
        hemi0 = canvas_stats(drv, "hemi-bs")[1]
        Select(drv.find_element(By.ID, "img-mode")).select_by_value("region")
        img = drv.find_elements(By.CSS_SELECTOR, "#img-panels canvas.img")[0]
        ActionChains(drv).move_to_element_with_offset(img, -120, -120) \
            .click_and_hold().move_by_offset(60, 60).release().perform()
        region1 = drv.find_element(By.ID, "hemi-region").text
        check(region1 != region0, "region: text changed (%s)" % region1)
        check(canvas_stats(drv, "hemi-bs")[1] != hemi0,
              "region: hemisphere map changed")
        shot(drv, shots, "hemisphere", "hemi")

        # zoom: the + button changes the drawn image
        Select(drv.find_element(By.ID, "img-mode")).select_by_value("pan")
        before = canvas_stats(drv, img.get_attribute("id") or "") \
            if img.get_attribute("id") else None
        pix0 = drv.execute_script(
            "var c=document.querySelector('#img-panels canvas.img');"
            "return c.toDataURL();")
        drv.find_element(By.ID, "img-controls-in").click()
        pix1 = drv.execute_script(
            "var c=document.querySelector('#img-panels canvas.img');"
            "return c.toDataURL();")
        check(pix0 != pix1, "zoom: the image changed after +")
        del before
        shot(drv, shots, "images_zoomed", "images")
        drv.find_element(By.ID, "img-controls-reset").click()
        shot(drv, shots, "images", "images")
        shot(drv, shots, "figures", "figures")
        shot(drv, shots, "header", "top")
        shot(drv, shots, "tables", "table3")
        drv.set_window_size(1500, drv.execute_script(
            "return document.body.scrollHeight") + 100)
        shot(drv, shots, "page")
        wide = drv.execute_script(
            "return document.documentElement.scrollWidth > "
            "document.documentElement.clientWidth")
        check(not wide, "page does not scroll sideways")

        errs = drv.execute_script("return OGM.errors")
        check(errs == [], "page's own error list empty %s" % errs)
        csp = drv.execute_script("return OGM.csp")
        check(csp == [], "no CSP violations %s" % csp)
        logs = [e for e in drv.get_log("browser")
                if e["level"] in ("SEVERE", "ERROR")]
        check(logs == [], "no console errors %s" % logs)
    finally:
        drv.quit()


if __name__ == "__main__":
    main()
    if failures:
        print("%d failure(s)" % len(failures))
        sys.exit(1)
    print("all checks passed")
