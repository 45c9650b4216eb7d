# Per motion: web videos (H.264 MP4, faststart) with faces blurred, posters, thumbnail strips.


rule video_motion:
    input:
        summary=results("motions", "{motion}", "ingest.json"),
        videos=video_inputs,
    output:
        table=results("motions", "{motion}", "videos.parquet"),
        folder=directory(results("motions", "{motion}", "video")),
        status=results("motions", "{motion}", "video.json"),
    params:
        raw=RAW,
        timeout_s=config["limits"]["stage_timeout_s"],
        video=config.get("video", {}),
    log:
        results("logs", "video", "{motion}.log"),
    benchmark:
        results("benchmarks", "video", "{motion}.tsv")
    conda:
        "../environment.yml"
    script:
        "../scripts/video.py"
