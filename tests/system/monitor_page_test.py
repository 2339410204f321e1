#!/usr/bin/python3
"""The monitor's page in a real browser (Debian's chromium, headless, driven by
chromium-driver and python3-selenium) against a short distributed run
started with --live 0 --allow-faults.

    monitor_page_test.py BUILD_DIR SOURCE_DIR [SCREENSHOT_DIR]

The map shows 4 UAVs alive and the charts advance; the page's kill button of
UAV 2 SIGKILLs that actor (the launcher says so), the map then shows 3 UAVs
and the health table marks actor 2 not alive; its restart button starts the
actor again and the map is back at 4. Screenshots of the page with 4 and with
3 UAVs go to SCREENSHOT_DIR (default: the run folder), to be looked at.
"""
import os
import shutil
import sys
import time
import unittest

from selenium.webdriver.common.by import By
from selenium.common.exceptions import NoSuchElementException, StaleElementReferenceException

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from live_run import LiveRun  # noqa: E402

BUILD, SOURCE = (os.path.abspath(a) for a in sys.argv[1:3])
sys.path.insert(0, os.path.join(SOURCE, "deploy"))
from tagtools.browser import open_browser  # noqa: E402
SHOTS = os.path.abspath(sys.argv[3]) if len(sys.argv) > 3 else None
LAUNCHER = os.path.join(SOURCE, "deploy", "run_local.py")


class PageTest(unittest.TestCase):
    def setUp(self):
        self.run_dir = os.path.join(os.environ.get("TMPDIR", "/tmp"), f"tag_page_{os.getpid()}")
        self.shots = SHOTS or self.run_dir
        os.makedirs(self.shots, exist_ok=True)
        self.run = LiveRun(LAUNCHER, BUILD, self.run_dir, 400, "--checkpoint-every", "1000",
                           "--allow-faults")
        self.browser = open_browser(window="1300,900")

    def tearDown(self):
        self.browser.quit()
        self.run.stop()  # the launcher stops every process it started
        shutil.rmtree(self.run_dir, ignore_errors=True)  # its screenshots too, unless SHOTS

    @property
    def lines(self):
        return self.run.lines

    def text(self, element_id):
        return self.browser.find_element(By.ID, element_id).text

    def wait_for(self, what, check, timeout=60):
        until = time.time() + timeout
        while time.time() < until:
            if check():
                return
            time.sleep(0.1)
        self.fail(f"waited {timeout} s for {what}; page says UAVs alive "
                  f"{self.text('alive-uavs')!r}\n" + "".join(self.lines[-20:]))

    def points(self):
        return int(self.browser.find_element(By.ID, "charts").get_attribute("data-points") or 0)

    def health_alive(self, agent):
        rows = self.browser.find_elements(By.CSS_SELECTOR, "#health tbody tr")
        return rows[agent].find_elements(By.TAG_NAME, "td")[1].text if len(rows) > agent else None

    def click(self, agent, action):
        # The table is redrawn with every frame: a row found may be gone a
        # moment later, so look again until the click lands.
        for _ in range(50):
            try:
                rows = self.browser.find_elements(By.CSS_SELECTOR, "#health tbody tr")
                button = rows[agent].find_element(By.TAG_NAME, "button")
                if button.text == action:
                    button.click()
                    return
            except (StaleElementReferenceException, IndexError, NoSuchElementException):
                pass
            time.sleep(0.05)
        self.fail(f"no '{action}' button for actor {agent}")

    def test_map_charts_and_fault_buttons(self):
        self.assertTrue(self.run.ready.wait(120) and self.run.url, "".join(self.lines))
        self.browser.get(self.run.url)
        self.wait_for("4 UAVs alive", lambda: self.text("alive-uavs") == "4")
        self.wait_for("the connection", lambda: self.text("connection") == "connected")
        first = self.points()
        self.wait_for("the charts to advance", lambda: self.points() > first + 5)
        self.wait_for("the health table", lambda: self.health_alive(2) == "yes")
        self.browser.save_screenshot(os.path.join(self.shots, "monitor_4_uavs.png"))

        self.click(2, "kill")
        self.wait_for("3 UAVs alive", lambda: self.text("alive-uavs") == "3")
        self.wait_for("actor 2 marked dead", lambda: self.health_alive(2) == "no")
        self.assertTrue(any("SIGKILL actor 2" in l and "asked by the live view" in l
                            for l in self.lines), "".join(self.lines))
        self.assertEqual(self.health_alive(1), "yes")
        after_kill = self.points()
        self.wait_for("the charts to advance after the kill", lambda: self.points() > after_kill)
        time.sleep(0.5)  # the map redraws on its next frame
        self.browser.save_screenshot(os.path.join(self.shots, "monitor_3_uavs.png"))

        self.click(2, "restart")
        self.wait_for("actor 2 restarted", lambda: any("restarting actor 2" in l for l in self.lines))
        self.wait_for("4 UAVs alive again", lambda: self.text("alive-uavs") == "4", timeout=90)


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1])
