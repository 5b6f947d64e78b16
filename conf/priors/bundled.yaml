# The priors built from the bundled synthetic pose bank (python -m dexvip.priors build).
path: ${oc.env:DEXVIP_ASSETS,assets}/priors/priors.json
