# Per motion: web videos (H.264 MP4, faststart) with faces blurred, posters, thumbnail strips.


rule video_motion:
    input:
        summary=results("motions", "{motion}", "ingest.json"),
        videos=video_inputs,
    output:
        table=results("motions", "{motion}", "videos.parquet"),
        folder=directory(results("motions", "{motion}", "video")),
    params:
        raw=RAW,
        video=config.get("video", {}),
    log:
        results("logs", "video", "{motion}.log"),
    benchmark:
        results("benchmarks", "video", "{motion}.tsv")
    conda:
        "../environment.yml"
    script:
        "../scripts/video.py"
