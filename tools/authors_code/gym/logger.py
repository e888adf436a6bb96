DEBUG, INFO, WARN, ERROR, DISABLED = 10, 20, 30, 40, 50
level = WARN


def set_level(new_level):
    global level
    level = new_level


def warn(msg, *args):
    if level <= WARN:
        print("WARN: " + (msg % args if args else msg))
