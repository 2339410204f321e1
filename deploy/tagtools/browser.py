"""A headless chromium driven by selenium (Debian's chromium, chromium-driver
and python3-selenium), started as the machine's closed network needs."""


def open_browser(window="1280,900"):
    """A headless chromium on a blank page; the caller quits it."""
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service
    opts = Options()
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
              "--disable-background-networking", "--disable-component-update", "--no-first-run",
              f"--window-size={window}"):
        opts.add_argument(a)
    opts.binary_location = "/usr/bin/chromium"
    browser = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=opts)
    browser.get("about:blank")
    return browser
