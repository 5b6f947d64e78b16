# Objects of the library's 'heldout_contactdb' set: the 13 real ContactDB objects outside quick_contactdb, for
# evaluating a policy trained on objects=quick or quick_contactdb on objects it never saw
# (python -m dexvip.evaluate checkpoint=... objects=heldout_contactdb).
set: heldout_contactdb
