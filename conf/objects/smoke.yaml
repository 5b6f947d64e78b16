# Objects of the library's 'smoke' set (dexvip.sim.objects.object_set).
set: smoke
